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
// holds. Each step is checked three ways: the `/v1/plan` requests the page
// sent (captured from the network), the drawing and tables (DOM), and the
// page's own state (`obstacles`, `selected`, `results`).
//
// Clearances are measured on the drawing itself: the points of the drawn
// polylines and the drawn obstacle circles, both in SVG user units (metres).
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
