// The path viewer (`GET /`) in a real browser: Debian's chromium, headless,
// driven by playwright-core, against a live `pedplan serve`.
//
// Run by `make browser-test` (tests/browser/run.sh starts the server and sets
// PEDPLAN_URL); by hand: `PEDPLAN_URL=http://127.0.0.1:8080/ node --test viewer.test.mjs`.
//
// The tests run in order on one page, each from the scene the last one left:
// the default scene (one obstacle), then obstacles added by clicks, one
// selected by a click and edited, one dragged, one deleted with the button and
// one with the Delete key, more than the policy takes, and the 16 a scene
// holds; then a crossing scene of moving obstacles (a typed and a dragged
// velocity, a departure time, the time slider and play). Each step is checked
// three ways: the `/v1/plan` requests the page sent (captured from the
// network), the drawing and tables (DOM), and the page's own state
// (`obstacles`, `selected`, `results`, and the clock `#scene[data-time]`).
//
// Clearances are measured on the drawing itself: the points of the drawn
// polylines and the drawn obstacle circles, both in SVG user units (metres).
// Two screenshots: PEDPLAN_SCREENSHOT (a still scene) and, beside it,
// viewer-moving.png (the crossing scene; PEDPLAN_SCREENSHOT_MOVING overrides).
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { mkdtempSync, mkdirSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { chromium } from "playwright-core";

const BASE = process.env.PEDPLAN_URL;
const SCREENSHOT = process.env.PEDPLAN_SCREENSHOT || "viewer.png";
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";

let browser /* a persistent context */, page, profile, trained, maxObstacles, cspHeader;
const consoleErrors = [];
const planRequests = []; // bodies of every POST v1/plan the page sent, in order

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
  page.on("request", (r) => {
    if (r.method() === "POST" && new URL(r.url()).pathname.endsWith("/v1/plan")) planRequests.push(JSON.parse(r.postData()));
  });
  const models = await (await fetch(new URL("v1/models", BASE))).json();
  const card = models.models.find((m) => m.id === models.default_model)?.card;
  trained = Boolean(card) && card.training?.config?.kind !== "random-fixture";
  maxObstacles = card?.max_obstacles;
  console.log(`# policy model: ${models.default_model} (${trained ? "trained" : "random fixture"}, max_obstacles ${maxObstacles})`);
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
    n, { timeout: 60_000 });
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

/** Smallest distance from drawn obstacle `i`'s circle to the drawn polyline `id` (negative inside). */
const drawnClearance = (id, i = 0) => page.evaluate(([id, i]) => {
  const o = document.querySelector(`#obstacles [data-obstacle="${i}"] circle`);
  const [cx, cy, r] = ["cx", "cy", "r"].map((a) => Number(o.getAttribute(a)));
  const pts = document.getElementById(id).getAttribute("points").trim().split(/\s+/).map((p) => p.split(",").map(Number));
  let best = Infinity;
  for (let k = 1; k < pts.length; k++) {
    const [ax, ay] = pts[k - 1], [bx, by] = pts[k];
    const dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    const t = len2 > 0 ? Math.max(0, Math.min(1, ((cx - ax) * dx + (cy - ay) * dy) / len2)) : 0;
    best = Math.min(best, Math.hypot(ax + t * dx - cx, ay + t * dy - cy));
  }
  return best - r;
}, [id, i]);

/** Sets an input (number or range) and waits for the replan; nothing to do when it already holds `value`. */
async function setNumber(id, value) {
  if (Number(await page.inputValue(`#${id}`)) === value) return;
  await redraw(() => page.fill(`#${id}`, String(value)));
}

/** The page's own state: its obstacle list and selection. */
const state = () => page.evaluate(() => ({ obstacles: JSON.parse(JSON.stringify(obstacles)), selected }));

/** The last `/v1/plan` request body sent for `planner`. */
function lastPlan(planner = "optimizer") {
  const r = planRequests.filter((b) => b.planner === planner).at(-1);
  assert.ok(r, `a ${planner} request was sent`);
  return r;
}

/** Viewport pixels of corridor point (x, y). */
const toScreen = (x, y) => page.evaluate(([x, y]) => {
  const p = new DOMPoint(x, -y).matrixTransform(document.getElementById("scene").getScreenCTM());
  return { x: p.x, y: p.y };
}, [x, y]);

/** Corridor metres per viewport pixel of the drawing. */
const metresPerPixel = () => page.evaluate(() => 1 / document.getElementById("scene").getScreenCTM().a);

/** What a click at corridor point (x, y) would land on: "floor", "obstacle i", or another id. */
const hitAt = (x, y) => page.evaluate(([x, y]) => {
  const p = new DOMPoint(x, -y).matrixTransform(document.getElementById("scene").getScreenCTM());
  const e = document.elementFromPoint(p.x, p.y);
  const g = e && e.closest("[data-obstacle]");
  return g ? `obstacle ${g.dataset.obstacle}` : e ? e.id || e.tagName : "nothing";
}, [x, y]);

/** Clicks corridor point (x, y), which must be empty floor, and waits for the replan. */
async function clickEmpty(x, y) {
  assert.equal(await hitAt(x, y), "floor", `(${x}, ${y}) is empty corridor space`);
  const p = await toScreen(x, y);
  await redraw(() => page.mouse.click(p.x, p.y));
}

/** Clicks the centre of obstacle `i` (drawn). */
async function clickObstacle(i) {
  const o = (await state()).obstacles[i];
  assert.equal(await hitAt(o.x, o.y), `obstacle ${i}`, `obstacle ${i}'s centre is on top`);
  const p = await toScreen(o.x, o.y);
  await page.mouse.click(p.x, p.y);
}

const near = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} vs ${b} (±${tol})`);
const obstacleCount = () => page.locator("#obstacles [data-obstacle]").count();

/** The drawing, the table and the last requests all hold exactly `expected` (a list of {x, y, radius, danger}). */
async function assertScene(expected, what) {
  const s = await state();
  assert.equal(s.obstacles.length, expected.length, `${what}: the page's obstacle list`);
  assert.equal(await obstacleCount(), expected.length, `${what}: drawn obstacles`);
  assert.equal(await page.locator("#obstacle-table tbody tr[data-obstacle-row]").count(), expected.length, `${what}: table rows`);
  assert.equal(await page.textContent("#obstacle-count"), `${expected.length} / 16`);
  for (const planner of ["policy", "optimizer"]) {
    const sent = lastPlan(planner);
    assert.equal(sent.obstacle, undefined, "the one-element form is never sent");
    assert.equal(sent.obstacles.length, expected.length, `${what}: obstacles in the last ${planner} request`);
    expected.forEach((e, i) => {
      for (const k of ["x", "y", "radius", "danger"]) near(sent.obstacles[i][k], e[k], 1e-9, `${what}: ${planner} request obstacles[${i}].${k}`);
    });
  }
  for (const [i, e] of expected.entries()) {
    const c = page.locator(`#obstacles [data-obstacle="${i}"] circle`);
    near(Number(await c.getAttribute("cx")), e.x, 1e-9, `drawn obstacle ${i} cx`);
    near(Number(await c.getAttribute("cy")), -e.y, 1e-9, `drawn obstacle ${i} cy`);
    near(Number(await c.getAttribute("r")), e.radius, 1e-9, `drawn obstacle ${i} r`);
    near(Number(await c.getAttribute("fill-opacity")), 0.2 + 0.6 * e.danger, 1e-3, `obstacle ${i} shaded by its danger`);
  }
}

/** The per-obstacle clearance cells show each drawn planner's `obstacle_clearances_m`. */
async function assertClearances(planners) {
  const res = await page.evaluate(() => JSON.parse(JSON.stringify(results)));
  const n = (await state()).obstacles.length;
  for (const c of planners) {
    const list = res[c].metrics.obstacle_clearances_m;
    assert.equal(list.length, n, `${c}: one clearance per obstacle`);
    const cells = await page.locator(`#obstacle-table td[data-clearance="${c}"]`).allTextContents();
    assert.deepEqual(cells, list.map((v) => v.toFixed(2)), `${c} clearances shown per obstacle`);
    near(Math.min(...list), res[c].metrics.min_clearance_m, 1e-12, `${c}: min_clearance_m is the smallest`);
  }
}

// ---- tests -------------------------------------------------------------------

test("the page is served with a strict content security policy", () => {
  assert.match(cspHeader, /default-src 'none'/);
  assert.match(cspHeader, /script-src 'sha256-/);
  assert.match(cspHeader, /connect-src 'self'/);
  assert.doesNotMatch(cspHeader, /unsafe-inline|unsafe-eval/);
});

const DEFAULT = { x: -1.2, y: 0, radius: 1, danger: 0.8 };

test("the default scene: one obstacle sent as a list, the policy, optimiser and SFM paths drawn with their breakdowns", async () => {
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
  await assertScene([DEFAULT], "default scene");
  assert.equal(lastPlan("optimizer").sfm, true, "the SFM comes with the optimiser's request");
  await assertClearances(["policy", "optimizer", "sfm"]);
  assert.equal((await state()).selected, 0, "the one obstacle starts selected");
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
  // Back to the default scene for what follows.
  await setNumber("goal-x", -2);
  await setNumber("obstacle-x", -1.2);
  await page.focus("#danger");
  await redraw(async () => { for (let i = 0; i < 20; i++) await page.keyboard.press("ArrowLeft"); });
  await page.focus("body");
  await assertScene([DEFAULT], "default scene again");
});

// The scene the next tests build, step by step.
const A = { x: 2.5, y: -5, radius: 1, danger: 0.5 };
const B = { x: -3, y: 5, radius: 1, danger: 0.5 };

test("a click in empty corridor space adds an obstacle there (radius 1, danger 0.5) and selects it", async () => {
  const sentBefore = planRequests.length;
  await clickEmpty(A.x, A.y);
  assert.ok(planRequests.length > sentBefore, "the click replanned");
  let s = await state();
  near(s.obstacles[1].x, A.x, 0.011, "added at the clicked x");
  near(s.obstacles[1].y, A.y, 0.011, "added at the clicked y");
  Object.assign(A, { x: s.obstacles[1].x, y: s.obstacles[1].y }); // the page rounds to 0.01 m
  await assertScene([DEFAULT, A], "after the first click");
  assert.equal(s.selected, 1, "the new obstacle is selected");
  assert.equal(await page.getAttribute("#scene", "data-selected"), "1");

  await clickEmpty(B.x, B.y);
  s = await state();
  Object.assign(B, { x: s.obstacles[2].x, y: s.obstacles[2].y });
  near(B.x, -3, 0.011, "added at the clicked x");
  near(B.y, 5, 0.011, "added at the clicked y");
  await assertScene([DEFAULT, A, B], "after the second click");
  assert.equal(s.selected, 2);
  assert.equal(await page.inputValue("#radius"), "1");
  assert.equal(await page.inputValue("#danger"), "0.5");
  assert.equal(await page.textContent("#selection"), "obstacle 2");
  // Each drawn obstacle carries its index; the selection ring sits on the selected one.
  assert.deepEqual(await page.locator("#obstacle-labels text").allTextContents(), ["0", "1", "2"]);
  assert.equal(await page.getAttribute("#selection-ring", "visibility"), "visible");
  near(Number(await page.getAttribute("#selection-ring", "cx")), B.x, 1e-9, "selection ring on obstacle 2");
  // Every planner answers with one clearance per obstacle, in the request's order, shown in the table.
  await assertClearances(["policy", "optimizer", "sfm"]);
  assert.ok(await page.isHidden("#errors"), await page.textContent("#errors"));
});

test("a click on an obstacle selects it without adding one; the radius and danger controls then act on it alone", async () => {
  const sentBefore = planRequests.length;
  await clickObstacle(1);
  let s = await state();
  assert.equal(s.selected, 1, "obstacle 1 selected");
  assert.equal(s.obstacles.length, 3, "a click on an obstacle adds none");
  assert.equal(await page.textContent("#selection"), "obstacle 1");
  assert.equal(await page.getAttribute("#obstacles [data-obstacle='1'] circle", "aria-pressed"), "true");
  assert.equal(await page.getAttribute("#obstacles [data-obstacle='2'] circle", "aria-pressed"), "false");
  assert.match(await page.getAttribute("#obstacle-table tr[data-obstacle-row='1']", "class"), /selected/);
  near(Number(await page.getAttribute("#selection-ring", "cx")), A.x, 1e-9, "selection ring on obstacle 1");
  near(Number(await page.inputValue("#obstacle-x")), A.x, 1e-9, "x control shows obstacle 1");
  near(Number(await page.inputValue("#obstacle-y")), A.y, 1e-9, "y control shows obstacle 1");
  await page.waitForTimeout(300);
  assert.equal(planRequests.length, sentBefore, "selecting alone does not replan");

  await page.focus("#radius");
  await redraw(() => page.keyboard.press("End"));
  await page.focus("#danger");
  await redraw(() => page.keyboard.press("Home"));
  A.radius = 2; A.danger = 0;
  await assertScene([DEFAULT, A, B], "after editing obstacle 1");
  assert.equal(await page.textContent("#radius-out"), "2.00");
  assert.equal(await page.textContent("#danger-out"), "0.00");
  near(Number(await page.getAttribute("#selection-ring", "r")), 2.05, 1e-9, "the ring follows the radius");

  // Selecting another one loads it into the controls, and edits go to it.
  await clickObstacle(0);
  assert.equal((await state()).selected, 0);
  assert.equal(await page.inputValue("#radius"), "1");
  assert.equal(await page.inputValue("#danger"), "0.8");
  await clickObstacle(1);
  assert.equal(await page.inputValue("#radius"), "2");
  assert.equal(await page.inputValue("#danger"), "0");
  await assertClearances(["policy", "optimizer", "sfm"]);
});

test("dragging an obstacle moves it (and selects it), and replans with its new centre", async () => {
  const start = await toScreen(B.x, B.y);
  const [dx, dy] = [60, 45]; // pixels: right and down the screen, i.e. +x and -y in the corridor
  const m = await metresPerPixel();
  const pathBefore = await page.getAttribute("#path-optimizer", "points");
  assert.equal(await hitAt(B.x, B.y), "obstacle 2");
  await redraw(async () => {
    await page.mouse.move(start.x, start.y);
    await page.mouse.down();
    await page.mouse.move(start.x + dx, start.y + dy, { steps: 6 });
    await page.mouse.up();
  });
  const s = await state();
  assert.equal(s.selected, 2, "the dragged obstacle is selected");
  assert.equal(s.obstacles.length, 3, "a drag adds nothing");
  near(s.obstacles[2].x, B.x + dx * m, 0.02, "moved right by the drag");
  near(s.obstacles[2].y, B.y - dy * m, 0.02, "moved down the corridor by the drag");
  Object.assign(B, { x: s.obstacles[2].x, y: s.obstacles[2].y });
  await assertScene([DEFAULT, A, B], "after the drag");
  assert.ok(B.x > -3 + 1.5 && B.y < 5 - 1, `moved well away: (${B.x}, ${B.y})`);
  near(Number(await page.inputValue("#obstacle-x")), B.x, 1e-9, "x control follows the drag");
  near(Number(await page.inputValue("#obstacle-y")), B.y, 1e-9, "y control follows the drag");
  assert.notEqual(await page.getAttribute("#path-optimizer", "points"), pathBefore, "replanned");
  await assertClearances(["policy", "optimizer", "sfm"]);
});

test("the Delete button removes the selected obstacle; the rest keep their order", async () => {
  assert.equal((await state()).selected, 2);
  await redraw(() => page.click("#delete-obstacle"));
  const s = await state();
  assert.equal(s.selected, null, "nothing is selected after a delete");
  await assertScene([DEFAULT, A], "after the Delete button");
  assert.ok(await page.isDisabled("#delete-obstacle"), "nothing to delete until one is selected");
  assert.ok(await page.isDisabled("#radius"));
  assert.equal(await page.getAttribute("#selection-ring", "visibility"), "hidden");
  await assertClearances(["policy", "optimizer", "sfm"]);
});

test("the Delete key removes the selected obstacle; Backspace in a number field edits the number", async () => {
  await clickObstacle(0);
  assert.equal((await state()).selected, 0);
  // Typing in a field never deletes an obstacle.
  await page.focus("#bias");
  await page.keyboard.press("End");
  await redraw(() => page.keyboard.press("Backspace"));
  assert.equal(await page.inputValue("#bias"), "4");
  assert.equal((await state()).obstacles.length, 2, "Backspace in a field kept the obstacles");
  await setNumber("bias", 40);
  // Focus back on the drawing (the selected obstacle), then the key.
  await clickObstacle(0);
  await redraw(() => page.keyboard.press("Delete"));
  assert.equal((await state()).selected, null);
  await assertScene([A], "after the Delete key");
  await assertClearances(["policy", "optimizer", "sfm"]);
});

// Empty spots for the next obstacles, clear of A (radius 2 at (2.5, -5)), the
// start (-1, -12) and the goal (-2, 10).
const SPOTS = [[-3, -7], [-2.5, -1], [0.5, 3.5], [3.5, 4], [-3.5, 7], [0, -8.5], [4, 8], [-4, -4],
               [1, 7.5], [-1, 4], [3.8, -0.5], [-4, 2], [1.5, -1.5], [-1.5, 7.8], [4.2, -9]];
let spotsUsed = 0;

test("more obstacles than the policy takes: the policy's 422 naming /obstacles is shown, the optimiser's path still drawn", async () => {
  assert.ok(Number.isInteger(maxObstacles) && maxObstacles >= 1 && maxObstacles < SPOTS.length, `max_obstacles ${maxObstacles}`);
  // A has danger 0, so it does not count: as many more as the model takes are still planned by the policy.
  for (const [x, y] of SPOTS.slice(0, maxObstacles)) await clickEmpty(x, y);
  spotsUsed = maxObstacles;
  assert.equal((await state()).obstacles.length, maxObstacles + 1);
  assert.ok(await page.isHidden("#errors"), `${maxObstacles} counting obstacles (and one of danger 0) are within the model's ${maxObstacles}`);
  assert.equal((await pointsOf("path-policy")).length, 12);
  assert.equal(lastPlan("policy").obstacles.length, maxObstacles + 1);
  await assertClearances(["policy", "optimizer", "sfm"]);

  // One more that counts is one too many.
  await clickEmpty(...SPOTS[spotsUsed++]);
  const n = maxObstacles + 2;
  assert.equal(lastPlan("policy").obstacles.length, n);
  assert.equal(lastPlan("optimizer").obstacles.length, n);
  assert.ok(await page.isVisible("#errors"));
  const policyError = await page.textContent('#errors [data-source="policy"]');
  assert.match(policyError, /422/);
  assert.match(policyError, /\/obstacles/);
  assert.match(policyError, /optimizer/, "the message points at the optimiser");
  assert.equal(await page.locator('#errors [data-source="optimizer"]').count(), 0);
  assert.equal((await pointsOf("path-policy")).length, 0, "no stale policy path");
  assert.equal((await pointsOf("path-optimizer")).length, 12, "the optimiser's path is still drawn");
  assert.ok((await pointsOf("path-sfm-trajectory")).length > 12, "the SFM still comes with the optimiser");
  assert.equal(await page.locator("#obstacles [data-obstacle]").count(), n, "every obstacle is drawn");
  await assertClearances(["optimizer", "sfm"]);
  assert.equal(await page.locator('#obstacle-table td[data-clearance="policy"]').count(), 0);
});

test("a scene holds at most 16 obstacles: a click on empty space then adds none and says why", async () => {
  for (const [x, y] of SPOTS.slice(spotsUsed)) {
    if ((await state()).obstacles.length === 16) break;
    await clickEmpty(x, y);
  }
  assert.equal((await state()).obstacles.length, 16);
  assert.equal(lastPlan("optimizer").obstacles.length, 16);
  assert.equal((await pointsOf("path-optimizer")).length, 12);
  const sentBefore = planRequests.length;
  const p = await toScreen(-4.5, -10.5);
  assert.equal(await hitAt(-4.5, -10.5), "floor");
  await page.mouse.click(p.x, p.y);
  assert.equal((await state()).obstacles.length, 16, "no 17th obstacle");
  assert.match(await page.textContent("#obstacle-note"), /at most 16/);
  await page.waitForTimeout(300);
  assert.equal(planRequests.length, sentBefore, "nothing to replan");
});

test("an invalid weight is shown to the user with the field it names", async () => {
  // Back to the default scene: empty the list (select by a click on the table row, then Delete), add one obstacle.
  while ((await state()).obstacles.length > 0) {
    await page.click("#obstacle-table tr[data-obstacle-row='0']");
    await page.keyboard.press("Delete");
  }
  assert.equal(await page.textContent("#obstacle-table tbody"), "no obstacles: click empty corridor space to add one");
  await clickEmpty(DEFAULT.x, DEFAULT.y);
  for (const k of ["x", "y", "radius", "danger"]) await setNumber({ x: "obstacle-x", y: "obstacle-y" }[k] || k, DEFAULT[k]);
  await page.focus("body");
  await assertScene([DEFAULT], "the default scene rebuilt");
  assert.ok(await page.isHidden("#errors"), await page.textContent("#errors"));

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

test("a three-obstacle scene is drawn and saved as a screenshot, with no unexpected console errors", async () => {
  await redraw(async () => {
    await page.selectOption("#preset", "default");
  });
  await setNumber("start-x", -1);
  await setNumber("goal-x", -2);
  // Two more obstacles, placed by clicks and then set exactly in the controls.
  const scene = [DEFAULT, { x: 2.2, y: -6, radius: 1.4, danger: 0.35 }, { x: -3.2, y: 5.5, radius: 0.8, danger: 1 }];
  for (const o of scene.slice(1)) {
    await clickEmpty(o.x, o.y);
    await setNumber("obstacle-x", o.x);
    await setNumber("obstacle-y", o.y);
    await setNumber("radius", o.radius);
    await setNumber("danger", o.danger);
  }
  await assertScene(scene, "the screenshot scene");
  await page.check("#show-sfm-path");
  await page.focus("body");
  assert.ok(await page.isHidden("#errors"), await page.textContent("#errors"));
  assert.equal((await pointsOf("path-sfm")).length, 12);
  await assertClearances(["policy", "optimizer", "sfm"]);
  mkdirSync(dirname(SCREENSHOT), { recursive: true });
  await page.screenshot({ path: SCREENSHOT });
  console.log(`# screenshot: ${SCREENSHOT}`);
  const unexpected = consoleErrors.filter((e) => !EXPECTED.test(e));
  assert.deepEqual(unexpected, []);
});

// ---- moving obstacles and the clock (docs/model.md §10.3, §10.4) --------------
//
// From here on the page shows a crossing scene (examples/scenes/crossing.json):
// a cyclist crossing the corridor at 4 m/s along y = 0 and a walker coming down
// it at 1 m/s, both met by the straight-line walker. Each check reads the
// drawing: a disc's cx, cy is where the page draws the obstacle at the time
// slider's clock (#scene[data-time]), a walker dot's cx, cy where it draws that
// planner's walker, a trace's x1, y1 → x2, y2 the track it draws.

const MOVING_SCREENSHOT = process.env.PEDPLAN_SCREENSHOT_MOVING || join(dirname(SCREENSHOT), "viewer-moving.png");
const CYCLIST = { x: 34.34, y: 0, radius: 1, danger: 0.9, vx: -4, vy: 0 };
const ONCOMING = { x: -1.8, y: 19.4, radius: 0.8, danger: 0.7, vx: 0, vy: -1 };

/** The clock the page draws at. */
const drawnClock = async () => Number(await page.getAttribute("#scene", "data-time"));

/** Sets the time slider to `t` (the browser snaps it to the slider's 0.05 s steps) and returns the clock the page then draws at. */
async function setClock(t) {
  await page.evaluate((t) => {
    const s = document.getElementById("time");
    s.value = String(t);
    s.dispatchEvent(new Event("input", { bubbles: true }));
  }, t);
  return drawnClock();
}

/** The test's own walker: linear between the timed points around `tau`, at the ends before and after. */
function walkerOn(pts, tau) {
  if (tau <= pts[0].t) return pts[0];
  for (let k = 1; k < pts.length; k++) {
    const a = pts[k - 1], b = pts[k];
    if (tau <= b.t) { const f = (tau - a.t) / (b.t - a.t); return { x: a.x + f * (b.x - a.x), y: a.y + f * (b.y - a.y) }; }
  }
  return pts.at(-1);
}

/** Distance from drawn point (x, y) to polyline `pts` (drawn coordinates). */
function toPolyline(pts, x, y) {
  let best = Infinity;
  for (let k = 1; k < pts.length; k++) {
    const [ax, ay] = pts[k - 1], [bx, by] = pts[k];
    const dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    const t = len2 > 0 ? Math.max(0, Math.min(1, ((x - ax) * dx + (y - ay) * dy) / len2)) : 0;
    best = Math.min(best, Math.hypot(ax + t * dx - x, ay + t * dy - y));
  }
  return best;
}

/** Each drawn planner's timed points, as the page got them: the planners' paths, the SFM's trajectory. */
async function timedResults() {
  const res = await page.evaluate(() => JSON.parse(JSON.stringify(results)));
  const out = {};
  for (const c of ["policy", "optimizer"]) if (res[c]) out[c] = res[c].path;
  if (res.sfm) out.sfm = res.sfm.trajectory;
  return out;
}

/**
 * What the page draws at its clock: every obstacle at centre + clock·velocity
 * (a still one at its centre), each planner's walker on its drawn path where
 * its timed points put it at the clock, and each moving obstacle's trace from
 * the departure to the last arrival. Returns the clock.
 */
async function assertDrawnAtClock(what) {
  const tau = await drawnClock();
  const s = await state();
  for (const [i, o] of s.obstacles.entries()) {
    const c = page.locator(`#obstacles [data-obstacle="${i}"] circle`);
    const moving = o.vx !== 0 || o.vy !== 0;
    near(Number(await c.getAttribute("cx")), o.x + (moving ? tau * o.vx : 0), 1e-9, `${what}: obstacle ${i} drawn x at clock ${tau}`);
    near(Number(await c.getAttribute("cy")), -(o.y + (moving ? tau * o.vy : 0)), 1e-9, `${what}: obstacle ${i} drawn y at clock ${tau}`);
    const trace = page.locator(`#traces [data-trace="${i}"]`);
    assert.equal(await trace.evaluate((e) => getComputedStyle(e).display !== "none"), moving, `${what}: obstacle ${i} has a trace iff it moves`);
  }
  const timed = await timedResults();
  const drawn = Object.keys(timed);
  assert.ok(drawn.includes("optimizer"), `${what}: the optimiser's path is drawn`);
  const t0 = Math.min(...drawn.map((c) => timed[c][0].t)), t1 = Math.max(...drawn.map((c) => timed[c].at(-1).t));
  for (const [i, o] of s.obstacles.entries()) {
    if (o.vx === 0 && o.vy === 0) continue;
    const line = page.locator(`#traces [data-trace="${i}"] .trace-line`);
    const [x1, y1, x2, y2] = await Promise.all(["x1", "y1", "x2", "y2"].map(async (a) => Number(await line.getAttribute(a))));
    near(x1, o.x + t0 * o.vx, 1e-9, `${what}: obstacle ${i}'s trace starts where it is at the departure`);
    near(y1, -(o.y + t0 * o.vy), 1e-9, `${what}: trace start y`);
    near(x2, o.x + t1 * o.vx, 1e-9, `${what}: obstacle ${i}'s trace ends where it is at the last arrival (${t1} s)`);
    near(y2, -(o.y + t1 * o.vy), 1e-9, `${what}: trace end y`);
  }
  const polyline = { policy: "path-policy", optimizer: "path-optimizer", sfm: "path-sfm-trajectory" };
  for (const c of ["policy", "optimizer", "sfm"]) {
    const dot = page.locator(`#walker-${c}`);
    if (!timed[c]) { assert.equal(await dot.getAttribute("visibility"), "hidden", `${what}: no ${c} walker without its path`); continue; }
    assert.equal(await dot.getAttribute("visibility"), "visible", `${what}: the ${c} walker is drawn`);
    const [cx, cy] = [Number(await dot.getAttribute("cx")), Number(await dot.getAttribute("cy"))];
    const want = walkerOn(timed[c], tau);
    near(cx, want.x, 1e-9, `${what}: the ${c} walker's x at clock ${tau}`);
    near(cy, -want.y, 1e-9, `${what}: the ${c} walker's y at clock ${tau}`);
    assert.ok(toPolyline(await pointsOf(polyline[c]), cx, cy) < 1e-9, `${what}: the ${c} walker is on its drawn path`);
  }
  return tau;
}

test("a still scene: nothing was ever sent with a velocity or a departure time, and the clock moves the walkers but no obstacle", async () => {
  assert.ok(planRequests.length > 20);
  for (const body of planRequests) {
    assert.equal(body.depart_s, undefined, "no depart_s in a still scene's request");
    for (const o of body.obstacles) assert.deepEqual(Object.keys(o).sort(), ["danger", "radius", "x", "y"], "a still obstacle is sent as before");
  }
  const sentBefore = planRequests.length;
  assert.equal(await drawnClock(), 0, "the clock starts at the departure");
  // Drag the slider's thumb by clicking its track at 60 %.
  const box = await page.locator("#time").boundingBox();
  await page.mouse.click(box.x + 0.6 * box.width, box.y + box.height / 2);
  const tau = await drawnClock();
  const timed = await timedResults();
  const t1 = Math.max(...Object.values(timed).map((p) => p.at(-1).t));
  assert.ok(tau > 0.4 * t1 && tau < 0.8 * t1, `the click set the clock to ${tau} of ${t1} s`);
  await assertDrawnAtClock("still scene");
  await assertScene([DEFAULT, { x: 2.2, y: -6, radius: 1.4, danger: 0.35 }, { x: -3.2, y: 5.5, radius: 0.8, danger: 1 }], "still obstacles stay put");
  await page.waitForTimeout(300);
  assert.equal(planRequests.length, sentBefore, "moving the clock does not replan");
  // The keys step it; End and Home go to the last arrival and the departure.
  await page.focus("#time");
  await page.keyboard.press("ArrowRight");
  near(await drawnClock(), tau + 0.05, 0.026, "ArrowRight steps the clock");
  await page.keyboard.press("End");
  near(await drawnClock(), t1, 0.05, "End: the last arrival");
  await assertDrawnAtClock("clock at the end");
  await page.keyboard.press("Home");
  assert.equal(await drawnClock(), 0);
  for (const c of Object.keys(timed)) {
    assert.equal(Number(await page.getAttribute(`#walker-${c}`, "cy")), 12, `at the departure the ${c} walker is on the start line`);
  }
  await page.focus("body");
});

test("a typed velocity is sent, the obstacle drawn at centre + clock × velocity with its trace, and bad values show the API's 422", async () => {
  while ((await state()).obstacles.length > 0) {
    await page.click("#obstacle-table tr[data-obstacle-row='0']");
    await page.keyboard.press("Delete");
  }
  await page.uncheck("#show-sfm-path");
  await clickEmpty(3, 0);
  assert.equal((await state()).selected, 0);
  // The velocity first (a still centre must be in the corridor, a moving one need not be).
  await setNumber("obstacle-vx", CYCLIST.vx);
  assert.deepEqual(lastPlan().obstacles[0].velocity, { x: -4, y: 0 }, "the typed velocity is sent");
  await setNumber("obstacle-x", CYCLIST.x);
  await setNumber("obstacle-y", CYCLIST.y);
  await setNumber("danger", CYCLIST.danger);
  const s = await state();
  assert.deepEqual(s.obstacles[0], CYCLIST, "the page's obstacle");
  assert.deepEqual(lastPlan("optimizer").obstacles, [{ x: 34.34, y: 0, radius: 1, danger: 0.9, velocity: { x: -4, y: 0 } }]);
  assert.equal(lastPlan("optimizer").depart_s, undefined, "a departure at 0 is not sent");
  assert.match(await page.textContent("#obstacle-table tr[data-obstacle-row='0'] [data-velocity-cell]"), /-4\.0, 0\.0/);
  assert.match(await page.textContent("#speed-out"), /4\.00 m\/s/);
  assert.ok(await page.isHidden("#errors") || (await page.locator('#errors [data-source="policy"]').count()) === 1,
            await page.textContent("#errors"));
  const policyError = await page.locator('#errors [data-source="policy"]').count() ? await page.textContent('#errors [data-source="policy"]') : null;
  if (policyError) {
    // A model that does not read velocities refuses the scene and points at the optimiser (§10.4).
    assert.match(policyError, /\/obstacles\/0\/velocity/);
    assert.match(policyError, /optimizer/);
  }
  // At the departure the cyclist is far off to the right; later it crosses the corridor.
  await assertDrawnAtClock("the cyclist at the departure");
  const tau = await setClock(6.05);
  near(tau, 6.05, 1e-9, "the slider's clock");
  near(Number(await page.getAttribute("#obstacles [data-obstacle='0'] circle", "cx")), 34.34 - 4 * 6.05, 1e-9, "the cyclist at 6.05 s");
  await assertDrawnAtClock("the cyclist in the corridor");
  // The selection ring, the number and the arrow (1 s of travel) go with it.
  near(Number(await page.getAttribute("#selection-ring", "cx")), 34.34 - 4 * tau, 1e-9, "the ring follows the drawn obstacle");
  near(Number(await page.getAttribute("#obstacle-labels text", "x")), 34.34 - 4 * tau, 1e-9, "its number too");
  const arrow = page.locator("#velocities [data-velocity-group='0'] .arrow");
  near(Number(await arrow.getAttribute("x2")) - Number(await arrow.getAttribute("x1")), -4, 1e-9, "the arrow is 1 s of travel");
  near(Number(await page.getAttribute("[data-velocity='0']", "cx")), 34.34 - 4 * (tau + 1), 1e-9, "its knob at the arrow's tip");

  // Too fast: the API's problem is shown, naming the field, and the page keeps working.
  await setNumber("obstacle-vx", 20);
  assert.ok(await page.isVisible("#errors"));
  const text = await page.textContent('#errors [data-source="optimizer"]');
  assert.match(text, /422/);
  assert.match(text, /\/obstacles\/0\/velocity/);
  assert.match(text, /at most 15 m\/s/);
  assert.equal((await pointsOf("path-optimizer")).length, 0, "no stale path");
  assert.equal(await page.getAttribute("#walker-optimizer", "visibility"), "hidden", "no walker without a path");
  // A half-typed number goes out as null: the API names that component.
  await redraw(() => page.fill("#obstacle-vy", ""));
  assert.match(await page.textContent('#errors [data-source="optimizer"]'), /\/obstacles\/0\/velocity\/y/);
  await redraw(() => page.fill("#obstacle-vy", "0"));
  await setNumber("obstacle-vx", -4);
  assert.equal((await pointsOf("path-optimizer")).length, 12, "planned again");
  assert.equal(await page.locator('#errors [data-source="optimizer"]').count(), 0);
  // Back to still: no velocity is sent (and a still centre must be in the corridor again).
  await setNumber("obstacle-vx", 0);
  assert.equal(lastPlan().obstacles[0].velocity, undefined, "velocity zero is not sent");
  assert.match(await page.textContent('#errors [data-source="optimizer"]'), /\/obstacles\/0\/x/);
  await setNumber("obstacle-vx", -4);
  assert.deepEqual((await state()).obstacles[0], CYCLIST);
  assert.equal(await page.locator('#errors [data-source="optimizer"]').count(), 0);
});

test("dragging a velocity arrow out of an obstacle's centre gives it a velocity; dragging the obstacle moves where it is at the clock", async () => {
  await page.focus("#time");
  await page.keyboard.press("Home");
  assert.equal(await drawnClock(), 0);
  await clickEmpty(-1.8, 5);
  const i = 1;
  assert.equal((await state()).selected, i);
  // The selected still obstacle has a knob beside it: drag it to 1 m below its centre, an arrow of 1 s.
  const knob = page.locator(`[data-velocity='${i}']`);
  assert.ok(await knob.isVisible(), "the selected still obstacle shows a velocity knob");
  assert.match(await knob.getAttribute("class"), /still/);
  const o = (await state()).obstacles[i];
  const from = await toScreen(Number(await knob.getAttribute("cx")), -Number(await knob.getAttribute("cy")));
  const to = await toScreen(o.x, o.y - 1);
  await redraw(async () => {
    await page.mouse.move(from.x, from.y);
    await page.mouse.down();
    await page.mouse.move(to.x, to.y, { steps: 8 });
    await page.mouse.up();
  });
  let s = await state();
  assert.equal(s.selected, i);
  assert.deepEqual([s.obstacles[i].vx, s.obstacles[i].vy], [0, -1], "the arrow's 1 s of travel is the velocity (0.1 m/s steps)");
  near(s.obstacles[i].x, o.x, 1e-9, "the centre stays");
  near(s.obstacles[i].y, o.y, 1e-9, "the centre stays");
  assert.deepEqual(lastPlan().obstacles[i].velocity, { x: 0, y: -1 }, "the dragged velocity is sent");
  assert.equal(await page.inputValue("#obstacle-vy"), "-1", "the typed fields show it");
  near(Number(await knob.getAttribute("cy")), -(o.y - 1), 1e-9, "the knob at the arrow's tip");

  // At a later clock, dragging the obstacle moves where it is drawn then: its clock-0 centre follows.
  const tau = await setClock(4);
  const at = { x: o.x, y: o.y - tau };
  const start = await toScreen(at.x, at.y);
  const [dx, dy] = [40, -30]; // pixels: +x, and up the screen (+y)
  const m = await metresPerPixel();
  await redraw(async () => {
    await page.mouse.move(start.x, start.y);
    await page.mouse.down();
    await page.mouse.move(start.x + dx, start.y + dy, { steps: 5 });
    await page.mouse.up();
  });
  s = await state();
  near(s.obstacles[i].x + tau * s.obstacles[i].vx, at.x + dx * m, 0.02, "drawn where it was dropped");
  near(s.obstacles[i].y + tau * s.obstacles[i].vy, at.y - dy * m, 0.02, "drawn where it was dropped");
  near(s.obstacles[i].y, at.y - dy * m + tau, 0.02, "its clock-0 centre is that less 4 s of travel");
  assert.deepEqual([s.obstacles[i].vx, s.obstacles[i].vy], [0, -1], "a move keeps the velocity");
  await assertDrawnAtClock("after the drag");

  // Shift-drag from the centre pulls out an arrow too; dragged back to the centre, the obstacle stops.
  const here = await toScreen(s.obstacles[i].x, s.obstacles[i].y - tau);
  await page.keyboard.down("Shift");
  await redraw(async () => {
    await page.mouse.move(here.x, here.y);
    await page.mouse.down();
    await page.mouse.move(here.x + 50, here.y, { steps: 4 });
    await page.mouse.move(here.x + 1, here.y + 1, { steps: 4 });
    await page.mouse.up();
  });
  await page.keyboard.up("Shift");
  s = await state();
  assert.deepEqual([s.obstacles[i].vx, s.obstacles[i].vy], [0, 0], "dragged back to its centre, it stands still");
  near(s.obstacles[i].y, at.y - dy * m, 0.03, "where it was drawn");
  assert.equal(lastPlan().obstacles[i].velocity, undefined);
  // The oncoming walker of the crossing scene, typed.
  for (const [id, v] of [["obstacle-vy", ONCOMING.vy], ["obstacle-x", ONCOMING.x], ["obstacle-y", ONCOMING.y], ["radius", ONCOMING.radius], ["danger", ONCOMING.danger]]) {
    await setNumber(id, v);
  }
  s = await state();
  assert.deepEqual(s.obstacles, [CYCLIST, ONCOMING]);
  assert.deepEqual(lastPlan("optimizer").obstacles, [
    { x: 34.34, y: 0, radius: 1, danger: 0.9, velocity: { x: -4, y: 0 } },
    { x: -1.8, y: 19.4, radius: 0.8, danger: 0.7, velocity: { x: 0, y: -1 } },
  ]);
  assert.equal(await page.locator('#errors [data-source="optimizer"]').count(), 0);
  await assertDrawnAtClock("the crossing scene");
});

test("the clearance table gives the clearance in space and time: from where each obstacle is when the walker gets there", async () => {
  assert.match(await page.textContent("#obstacle-table caption"), /in space and time/);
  const res = await page.evaluate(() => JSON.parse(JSON.stringify(results)));
  const planners = ["policy", "optimizer", "sfm"].filter((c) => res[c]);
  await assertClearances(planners);
  const s = await state();
  // The planners' path times are the metrics' sample times at the nodes (§10.4); the SFM's are its own walk's.
  for (const c of planners.filter((c) => c !== "sfm")) {
    const path = res[c].path;
    for (const [i, o] of s.obstacles.entries()) {
      // The samples include the 12 nodes, each reached at its t: the clearance is at most the nodes' own.
      const atNodes = Math.min(...path.map((p) => Math.hypot(p.x - (o.x + p.t * o.vx), p.y - (o.y + p.t * o.vy)) - o.radius));
      const still = Math.min(...path.map((p) => Math.hypot(p.x - o.x, p.y - o.y) - o.radius));
      const shown = res[c].metrics.obstacle_clearances_m[i];
      assert.ok(shown <= atNodes + 1e-9, `${c}, obstacle ${i}: ${shown} ≤ ${atNodes} (space and time at the nodes)`);
      if (i === 0) assert.ok(Math.abs(shown - still) > 1, `${c}: not the clearance from the cyclist's clock-0 centre (${still})`);
    }
  }
});

test("the departure time is sent as depart_s and shifts every t; the clock runs from it; a bad one shows the API's 422", async () => {
  await setNumber("depart", 3);
  assert.equal(lastPlan("optimizer").depart_s, 3);
  const timed = await timedResults();
  for (const [c, pts] of Object.entries(timed)) near(pts[0].t, 3, 1e-9, `${c} leaves at 3 s`);
  assert.equal(await page.getAttribute("#time", "min"), "3", "the slider starts at the departure");
  assert.ok((await drawnClock()) >= 3);
  const walk = await page.locator('#breakdown [data-metric="walking_time_s"] td').allTextContents();
  const opt = timed.optimizer;
  assert.ok(walk.includes((opt.at(-1).t - 3).toFixed(1)), `walking time is arrival less departure: ${walk}`);
  await setClock(3);
  await assertDrawnAtClock("at the departure of 3 s");
  assert.equal(Number(await page.getAttribute("#walker-optimizer", "cy")), 12, "on the start line at its departure");
  await setClock(9.5);
  await assertDrawnAtClock("at 9.5 s");
  // Out of range: the API's problem, naming /depart_s.
  await setNumber("depart", -1);
  const text = await page.textContent('#errors [data-source="optimizer"]');
  assert.match(text, /\/depart_s/);
  assert.match(text, /422/);
  assert.equal((await pointsOf("path-optimizer")).length, 0);
  // Back to 0: not sent.
  await setNumber("depart", 0);
  assert.equal(lastPlan("optimizer").depart_s, undefined, "a departure at 0 is not sent");
  assert.equal(await page.locator('#errors [data-source="optimizer"]').count(), 0);
  assert.equal(await page.getAttribute("#time", "min"), "0");
});

test("play runs the clock to the last arrival, the walkers and obstacles moving with it; the crossing scene is saved as a screenshot", async () => {
  await page.focus("#time");
  await page.keyboard.press("Home");
  const sentBefore = planRequests.length;
  await page.selectOption("#play-speed", "4");
  await page.click("#play");
  assert.equal(await page.getAttribute("body", "data-playing"), "true");
  assert.equal(await page.textContent("#play"), "Pause");
  await page.waitForFunction(() => Number(document.getElementById("scene").dataset.time) > 2, null, { timeout: 10_000 });
  // One frame's drawing, read at once: the cyclist and the walker agree with the clock.
  const frame = await page.evaluate(() => ({
    tau: Number(document.getElementById("scene").dataset.time),
    cx: Number(document.querySelector("#obstacles [data-obstacle='0'] circle").getAttribute("cx")),
    walker: Number(document.getElementById("walker-optimizer").getAttribute("cy")),
  }));
  near(frame.cx, CYCLIST.x + frame.tau * CYCLIST.vx, 1e-9, `the cyclist at ${frame.tau} s while playing`);
  near(frame.walker, -walkerOn((await timedResults()).optimizer, frame.tau).y, 1e-9, "the walker while playing");
  await page.click("#play");
  assert.equal(await page.getAttribute("body", "data-playing"), "false");
  const paused = await drawnClock();
  await page.waitForTimeout(300);
  assert.equal(await drawnClock(), paused, "paused");
  await assertDrawnAtClock("paused");
  // Played to the end, it stops at the last arrival.
  await page.click("#play");
  await page.waitForFunction(() => document.body.dataset.playing === "false", null, { timeout: 30_000 });
  const timed = await timedResults();
  const t1 = Math.max(...Object.values(timed).map((p) => p.at(-1).t));
  near(await drawnClock(), t1, 1e-9, "stopped at the last arrival");
  await assertDrawnAtClock("at the end of play");
  assert.equal(planRequests.length, sentBefore, "playing does not replan");

  // The screenshot: the moment the cyclist crosses the optimiser's path, the walker behind it.
  const opt = timed.optimizer;
  const k = opt.findIndex((p) => p.y >= 0);
  const crossX = opt[k].x; // the optimiser's path where it crosses the cyclist's line y = 0
  const meet = (crossX - CYCLIST.x) / CYCLIST.vx;
  await page.keyboard.press("Escape");
  const tau = await setClock(meet);
  await assertDrawnAtClock("the screenshot");
  const walker = walkerOn(opt, tau);
  console.log(`# crossing: the cyclist crosses the optimiser's path at ${tau.toFixed(2)} s; the optimiser's walker is then at y ${walker.y.toFixed(2)} m, reaching y = 0 at ${opt[k].t.toFixed(2)} s`);
  await page.focus("body");
  mkdirSync(dirname(MOVING_SCREENSHOT), { recursive: true });
  await page.screenshot({ path: MOVING_SCREENSHOT });
  console.log(`# screenshot: ${MOVING_SCREENSHOT}`);
  const unexpected = consoleErrors.filter((e) => !EXPECTED.test(e));
  assert.deepEqual(unexpected, []);
});
