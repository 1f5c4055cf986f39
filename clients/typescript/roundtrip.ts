// SDK round trip: the TypeScript client generated from openapi/openapi.json
// (@hey-api/openapi-ts, into generated/) against a live server, the
// counterpart of scripts/sdk_roundtrip.py. Usage (after `npm run build`):
//   node dist/roundtrip.js BASE_URL [API_KEY]
// With API_KEY (a server started with --api-keys-file) every /v1 call sends
// it as a bearer token, and a call without it (or with a wrong one) must be a
// 401 Problem.
//
// Every call goes through the generated, typed functions; every 2xx answer is
// checked at run time against the document's schema by the generated zod
// validators (a mismatch fails the call), and every error body is parsed with
// the generated Problem schema. Prints `ok  <what>` per check; exits 1 on the
// first failure.

import { type Client, createClient } from './generated/client/index.js';
import {
  evaluate,
  health,
  listModels,
  listPersonalities,
  plan,
  planBatch,
  readiness,
  type EvaluateRequest,
  type Frame,
  type Obstacle,
  type Personality,
  type PlannerKind,
  type PlanRequest,
  type PlanResponse,
  type Point,
  type Problem,
} from './generated/index.js';
import { zProblem } from './generated/zod.gen.js';
import { prettifyError, ZodError } from 'zod';

class RoundTripFailure extends Error {}

function fail(what: string): never {
  throw new RoundTripFailure(`SDK round trip (TypeScript) FAILED: ${what}`);
}

function check(cond: boolean, what: string): void {
  if (!cond) fail(what);
  passed(what);
}

/** A check made by ok() (the generated validator) or problem() (the Problem schema) just before. */
function passed(what: string): void {
  console.log(`ok  ${what}`);
}

/** Within 1e-9 of each other, relative to the larger (absolute below 1). */
const close = (a: number, b: number): boolean => Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(a), Math.abs(b));
/** The same reward to 1e-9 relative: a path posted back scores what the plan said. */
const sameReward = (a: number, b: number): boolean => Math.abs(a - b) <= 1e-9 * Math.max(Math.abs(a), Math.abs(b));
const sameList = <T>(a: readonly T[], b: readonly T[]): boolean => a.length === b.length && a.every((v, i) => v === b[i]);

// What the generated functions resolve to without `throwOnError`.
type Outcome<T, E> = ({ data: T; error: undefined } | { data: undefined; error: E }) & { response: Response };

/** The answer of a call that must succeed (its body already checked by the generated validator). */
async function ok<T, E>(what: string, call: Promise<Outcome<T, E>>): Promise<T> {
  const r = await call.catch((err: unknown) => {
    if (err instanceof ZodError) fail(`${what}: the answer does not match its schema:\n${prettifyError(err)}`);
    throw err;
  });
  if (r.error !== undefined) fail(`${what}: HTTP ${r.response.status} ${JSON.stringify(r.error)}`);
  return r.data as T;
}

/** The Problem of a call that must fail with `status`, parsed with the generated schema. */
async function problem<T, E>(what: string, status: number, call: Promise<Outcome<T, E>>): Promise<{ problem: Problem; response: Response }> {
  const r = await call;
  if (r.response.status !== status) fail(`${what}: HTTP ${r.response.status}, want ${status}`);
  if (r.response.headers.get('content-type') !== 'application/problem+json') fail(`${what}: not application/problem+json`);
  const parsed = zProblem.safeParse(r.error);
  if (!parsed.success) fail(`${what}: the body is not a Problem: ${parsed.error.message}`);
  return { problem: parsed.data, response: r.response };
}

const pointers = (p: Problem): string[] => (p.errors ?? []).map((e) => e.pointer);

/** A plan's 12 points as the 12-tuple EvaluateRequest.path is typed as; `keepTime` keeps each `t` (ignored by the server). */
function twelve(points: readonly Point[], keepTime = false): EvaluateRequest['path'] {
  if (points.length !== 12) fail(`a path of ${points.length} points, want 12`);
  return points.map(({ x, y, t }) => (keepTime ? { x, y, t } : { x, y })) as EvaluateRequest['path'];
}

const COMPONENTS = ['shortest_path', 'direction_change', 'parallel', 'walking_side', 'boundary', 'obstacle'] as const;

async function main(baseUrl: string, apiKey: string | undefined): Promise<void> {
  // Plans (the optimiser, the SFM) can take a while on a debug build.
  const timeout = (input: RequestInfo | URL, init?: RequestInit): Promise<Response> =>
    fetch(input, { ...init, signal: AbortSignal.timeout(60_000) });
  const client: Client = createClient({ baseUrl, auth: apiKey, fetch: timeout });
  const anonymous = createClient({ baseUrl, fetch: timeout });

  const alive = await ok('health', health({ client: anonymous }));
  const ready = await ok('readiness', readiness({ client: anonymous }));
  check(alive.status === 'ok' && ready.models >= 1, 'health and readiness answer without a key');
  if (apiKey) {
    const denied = await problem('models without the key', 401, listModels({ client: anonymous }));
    passed('without the key: a 401 parsed as Problem');
    check(denied.problem.type === '/problems/unauthorized', 'the Problem is /problems/unauthorized');
    check((denied.response.headers.get('www-authenticate') ?? '').startsWith('Bearer'), 'WWW-Authenticate starts with Bearer');
    const wrong = createClient({ baseUrl, auth: `${apiKey}-wrong`, fetch: timeout });
    const refused = await problem('plan with a wrong key', 401, plan({ client: wrong, body: { start: { x: 0 }, goal: { x: 0 } } }));
    check(refused.problem.type === '/problems/unauthorized', 'a wrong key: a 401 /problems/unauthorized too');
  }

  const obstacle: Obstacle = { x: -1.2, y: 0.0, radius: 1.0, danger: 0.8 };
  const personality: Personality = { preset: 'default', weights: { obstacle: 0.2 }, bias: 40.0, walking_side: 'left' };
  const planRequest = (planner: PlannerKind, sfm: boolean): PlanRequest => ({
    start: { x: -1.0, y: -12.0 },
    goal: { x: -2.0 },
    obstacle,
    personality,
    planner,
    sfm,
  });

  let optimum: PlanResponse | undefined;
  for (const planner of ['policy', 'optimizer'] as const) {
    const r = await ok(`plan (${planner})`, plan({ client, body: planRequest(planner, true) }));
    passed(`plan (${planner}, sfm) parses as PlanResponse`);
    const [first, last] = [r.path[0], r.path[r.path.length - 1]];
    check(r.path.length === 12 && first?.x === -1.0 && first.y === -12.0 && last?.y === 10.0, `${planner}: 12 points, start to goal`);
    check(r.planner === planner, `${planner}: the planner is echoed`);
    check(r.sfm != null && typeof r.sfm.reached_goal === 'boolean' && r.sfm.path.length === 12, `${planner}: the SFM baseline is there`);
    const total = COMPONENTS.reduce((sum, k) => sum + r.reward.components[k].weighted, 0);
    check(close(total, r.reward.total), `${planner}: components sum to the total`);
    // The plan's path posted back scores the reward the plan said.
    const e = await ok('evaluate', evaluate({
      client,
      body: { start: { x: -1.0 }, goal: { x: -2.0 }, obstacle, personality, path: r.path },
    }));
    check(sameReward(e.reward.total, r.reward.total), `${planner}: its path posted to evaluate scores the same total (${r.reward.total})`);
    check(sameList(e.path.map((p) => p.t), r.path.map((p) => p.t)), `${planner}: evaluate answers the path with the plan's times`);
    if (planner === 'optimizer') optimum = r;
  }
  if (!optimum) fail('no optimiser plan');

  // Times: t_0 = 0, each step its length over the personality's speed.
  const steps = optimum.path.slice(1).reduce((sum, b, i) => {
    const a = optimum.path[i]!;
    return sum + Math.hypot(b.x - a.x, b.y - a.y) / 1.34;
  }, 0);
  check(optimum.path[0]?.t === 0 && Math.abs(optimum.path[11]!.t - steps) < 1e-9, 'path times at 1.34 m/s');
  const sfm = optimum.sfm!;
  check(sfm.path[0]?.t === 0 && sfm.path[11]?.t === sfm.trajectory?.[sfm.trajectory.length - 1]?.t, "SFM path times: 0 to the walk's end");

  const b = await ok('batch', planBatch({
    client,
    body: { queries: [planRequest('policy', false), planRequest('optimizer', false), planRequest('policy', false)] },
  }));
  check(b.results.length === 3 && sameList(b.results.map((x) => x.planner), ['policy', 'optimizer', 'policy']), 'batch of 3 parses as BatchResponse, in order');

  await worldFrame(client, obstacle);

  const p = await ok('personalities', listPersonalities({ client }));
  const names = new Set(p.presets.map((x) => x.name));
  check(names.has('default') && names.has('cautious'), 'list_personalities parses and lists the presets');
  const speed = (name: string): number => p.presets.find((x) => x.name === name)?.speed_mps ?? NaN;
  check(speed('default') === 1.34 && speed('hurried') > 1.34 && 1.34 > speed('cautious'), 'presets carry speed_mps');
  const m = await ok('models', listModels({ client }));
  check(m.models.length >= 1 && m.models.every((x) => x.card.max_obstacles >= 1), `list_models parses and lists ${m.models.length} model(s)`);

  const radius = await problem('a radius of 3', 422, plan({
    client,
    body: { start: { x: -1.0 }, goal: { x: -2.0 }, obstacle: { x: 0.0, y: 0.0, radius: 3.0, danger: 0.5 } },
  }));
  check(radius.problem.type === '/problems/validation', 'an out-of-range radius is a 422 parsed as Problem');
  check(pointers(radius.problem).includes('/obstacle/radius'), 'the Problem names /obstacle/radius');
  const heading = await problem('a heading of 400°', 422, plan({
    client,
    body: { frame: { origin: { x: 0.0, y: 0.0 }, heading_deg: 400.0 }, start: { x: -1.0, y: 0.0 }, goal: { x: -2.0, y: 1.0 } },
  }));
  check(pointers(heading.problem).includes('/frame/heading_deg'), 'a heading of 400° is a 422 naming /frame/heading_deg');

  await severalObstacles(client, personality);
  console.log('SDK round trip (TypeScript) passed');
}

/** The corridor at 30° with its start line centred at (100, 50): every point in and out is a world point. */
async function worldFrame(client: Client, obstacle: Obstacle): Promise<void> {
  const h = (30.0 * Math.PI) / 180;
  const forward = [Math.cos(h), Math.sin(h)] as const;
  const right = [Math.sin(h), -Math.cos(h)] as const;
  const world = (x: number, y: number): { x: number; y: number } => ({
    x: 100.0 + x * right[0] + (y + 12) * forward[0],
    y: 50.0 + x * right[1] + (y + 12) * forward[1],
  });
  const frame: Frame = { origin: { x: 100.0, y: 50.0 }, heading_deg: 30.0 };
  const start = world(-1.0, -12.0);
  const goal = world(-2.0, 10.0);
  const worldObstacle: Obstacle = { ...world(obstacle.x, obstacle.y), radius: obstacle.radius, danger: obstacle.danger };
  const at = (p: { x: number; y: number } | undefined, q: { x: number; y: number }): boolean =>
    p !== undefined && Math.hypot(p.x - q.x, p.y - q.y) < 1e-9;
  const request = (planner: PlannerKind): PlanRequest => ({
    frame,
    start,
    goal,
    obstacle: worldObstacle,
    personality: { preset: 'hurried', speed_mps: 2.0 },
    planner,
  });

  const w = await ok('world-frame plan', plan({ client, body: request('optimizer') }));
  passed('a world-frame plan parses as PlanResponse');
  check(at(w.path[0], start) && at(w.path[11], goal), 'the world-frame path runs from the world start to the world goal');
  check(Math.abs(w.path[11]!.t - w.metrics.length_m / 2.0) < 1e-9, 'speed_mps 2.0 sets the times');
  const e = await ok('world-frame evaluate', evaluate({
    client,
    body: { frame, start, goal, obstacle: worldObstacle, personality: { preset: 'hurried' }, path: twelve(w.path, true) },
  }));
  check(Math.abs(e.metrics.length_m - w.metrics.length_m) < 1e-6 && sameReward(e.reward.total, w.reward.total),
    'a world-frame path posted back with its t evaluates to the same reward');

  // A batch mixing world-frame and corridor-frame queries: results in order, each in its query's frame.
  const corridor: PlanRequest = { start: { x: 2.0 }, goal: { x: 1.0 }, obstacle, planner: 'policy' };
  const b = await ok('world-frame batch', planBatch({
    client,
    body: { queries: [request('policy'), corridor, request('optimizer'), { ...corridor, planner: 'optimizer' }] },
  }));
  check(sameList(b.results.map((x) => x.planner), ['policy', 'policy', 'optimizer', 'optimizer']), 'a batch with world-frame queries keeps their order');
  const [w0, c1, w2, c3] = b.results;
  check([w0, w2].every((r) => at(r?.path[0], start) && at(r?.path[11], goal)), 'batch: the world-frame results are world points, start to goal');
  check([c1, c3].every((r) => at(r?.path[0], { x: 2.0, y: -12.0 }) && at(r?.path[11], { x: 1.0, y: 10.0 })),
    'batch: the corridor-frame results stay in the corridor frame');
  check(sameReward(w2!.reward.total, w.reward.total), 'batch: the world-frame optimiser query plans as alone');
}

/** Three obstacles: plan (both planners, with the SFM), batch and evaluate keep
 * them in the request's order in `metrics.obstacle_clearances_m`; bad lists are
 * 422s naming the field. */
async function severalObstacles(client: Client, personality: Personality): Promise<void> {
  // Listed out of their order along the corridor; the straight line x = -1 runs through the middle one only.
  const three: Obstacle[] = [
    { x: 3.5, y: -6.0, radius: 0.8, danger: 0.4 },
    { x: -1.0, y: 0.0, radius: 1.0, danger: 0.9 },
    { x: -3.0, y: 5.0, radius: 1.5, danger: 0.6 },
  ];
  const request = (obstacles: Obstacle[], planner: PlannerKind = 'policy', sfm = false): PlanRequest => ({
    start: { x: -1.0 },
    goal: { x: -0.5 },
    obstacles,
    personality,
    planner,
    sfm,
  });
  const scored = (obstacles: Obstacle[], path: readonly Point[]) =>
    ok('evaluate', evaluate({ client, body: { start: { x: -1.0 }, goal: { x: -0.5 }, obstacles, personality, path: twelve(path) } }));

  let optimum: PlanResponse | undefined;
  for (const planner of ['policy', 'optimizer'] as const) {
    const r = await ok(`plan with 3 obstacles (${planner})`, plan({ client, body: request(three, planner, true) }));
    passed(`plan with 3 obstacles (${planner}) parses as PlanResponse`);
    const c = r.metrics.obstacle_clearances_m;
    check(c.length === 3, `${planner}: one clearance per obstacle (${c})`);
    check(r.metrics.min_clearance_m === Math.min(...c), `${planner}: min_clearance_m is the smallest of them`);
    check(r.sfm?.metrics.obstacle_clearances_m.length === 3, `${planner}: the SFM's metrics list 3 clearances too`);
    // The same path scored obstacle by obstacle, in the one-element form:
    // each clearance is that obstacle's own, so the order is the request's.
    const alone: number[] = [];
    for (const o of three) {
      const e = await ok('evaluate', evaluate({
        client,
        body: { start: { x: -1.0 }, goal: { x: -0.5 }, obstacle: o, personality, path: twelve(r.path) },
      }));
      alone.push(e.metrics.obstacle_clearances_m[0]!);
    }
    check(sameList(alone, c), `${planner}: clearances in the request's order`);
    if (planner === 'optimizer') optimum = r;
  }

  const straight: Point[] = [{ x: -1.0, y: -12.0 }, ...Array.from({ length: 10 }, (_, k) => ({ x: -1.0, y: -10.0 + 2.0 * k })), { x: -0.5, y: 10.0 }];
  const e = await scored(three, straight);
  const c = e.metrics.obstacle_clearances_m;
  check(c.length === 3 && c[1]! < 0.0 && 0.0 < c[0]! && c[2]! > 0.0, `evaluate: only the second obstacle is entered (${c})`);
  check(Math.abs(c[1]! + 1.0) < 1e-9, 'evaluate: a path through the centre has clearance -radius');
  const rev = await scored([...three].reverse(), straight);
  check(sameList(rev.metrics.obstacle_clearances_m, [...c].reverse()), 'evaluate: a reversed list reverses the clearances');
  const opt = await scored(three, optimum!.path);
  check(sameReward(opt.reward.total, optimum!.reward.total), "evaluating the optimiser's 3-obstacle path gives its reward");

  const b = await ok('batch', planBatch({
    client,
    body: { queries: [request(three), request(three.slice(0, 1)), request([]), request([...three].reverse(), 'optimizer')] },
  }));
  check(sameList(b.results.map((x) => x.metrics.obstacle_clearances_m.length), [3, 1, 0, 3]), "batch: each result lists its own query's obstacles");
  check(b.results[2]?.metrics.min_clearance_m == null, 'batch: no obstacles, min_clearance_m is null');

  // Bad input in either form, and both forms at once.
  const both = await problem('both forms', 422, plan({
    client,
    body: { start: { x: -1.0 }, goal: { x: -0.5 }, obstacle: three[0], obstacles: three.slice(1) },
  }));
  check(pointers(both.problem).includes('/obstacle'), 'obstacle and obstacles at once: a 422 naming /obstacle');
  const badEntry = [three[0]!, { x: 0.0, y: 0.0, radius: 3.0, danger: 0.5 }, three[2]!];
  const badPlan = await problem('a bad entry', 422, plan({ client, body: request(badEntry) }));
  check(pointers(badPlan.problem).includes('/obstacles/1/radius'), 'plan: a bad entry is a 422 naming /obstacles/1/radius');
  const badBatch = await problem('a bad entry in a batch', 422, planBatch({ client, body: { queries: [request(three), request(badEntry)] } }));
  check(pointers(badBatch.problem).includes('/queries/1/obstacles/1/radius'), 'batch: a bad entry is a 422 naming /queries/1/obstacles/1/radius');
  const seventeen = Array.from({ length: 17 }, (_, i): Obstacle => ({ x: 4.0, y: -10.0 + i, radius: 0.5, danger: 0.3 }));
  const tooMany = await problem('17 obstacles', 422, plan({ client, body: request(seventeen, 'optimizer') }));
  check(sameList(pointers(tooMany.problem), ['/obstacles']), '17 obstacles: a 422 naming /obstacles');
  const inside = await problem('a start inside an obstacle', 422, evaluate({
    client,
    body: {
      start: { x: -1.0 },
      goal: { x: -0.5 },
      obstacles: [three[0]!, three[1]!, { x: -1.0, y: -11.5, radius: 1.0, danger: 0.5 }],
      path: twelve(straight),
    },
  }));
  const msg = (inside.problem.errors ?? []).filter((err) => err.pointer === '/start').map((err) => err.message);
  check(msg.length > 0 && msg[0]!.includes('/obstacles/2'), 'a start inside the third obstacle: /start, naming /obstacles/2');

  // A cyclist crossing y = 0 at 4 m/s, timed to meet a walker leaving at
  // clock 30 s at y = 0 (12 m along at 1.34 m/s).
  const meet = 30.0 + 12.0 / 1.34;
  const cyclist: Obstacle = { x: -1.5 + 4.0 * meet, y: 0.0, radius: 1.0, danger: 0.9, velocity: { x: -4.0, y: 0.0 } };
  const moving: PlanRequest = { start: { x: -1.0 }, goal: { x: -2.0 }, obstacle: cyclist, depart_s: 30.0, planner: 'optimizer' };
  const m = await ok('a moving obstacle', plan({ client, body: moving }));
  check(m.path[0].t === 30.0, 'a moving obstacle and depart_s: times are clock times from 30 s');
  check((m.metrics.min_clearance_m ?? -1) >= 0.0, 'the optimiser passes the cyclist in space and time');
  const cards = await ok('list_models', listModels({ client }));
  if (!cards.models[0]?.card.moving_obstacles) {
    const refused = await problem('a policy model that does not read motion', 422, plan({ client, body: { ...moving, planner: 'policy' } }));
    check(sameList(pointers(refused.problem), ['/obstacle/velocity']), 'a policy model that does not read motion: a 422 naming /obstacle/velocity');
  }
}

const [baseUrl, apiKey] = process.argv.slice(2);
if (!baseUrl) {
  console.error('usage: node dist/roundtrip.js BASE_URL [API_KEY]');
  process.exit(2);
}
main(baseUrl, apiKey).catch((err: unknown) => {
  console.error(err instanceof RoundTripFailure ? err.message : `SDK round trip (TypeScript) FAILED: ${err instanceof Error ? err.stack : String(err)}`);
  process.exit(1);
});
