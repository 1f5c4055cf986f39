// The README's snippet (clients/typescript/README.md), type-checked and run
// against the live server by `scripts/e2e.sh ts`:
//   node dist/example.js [BASE_URL] [API_KEY]
import { createClient } from './generated/client/index.js';
import { plan, planBatch, type Frame, type PlanRequest } from './generated/index.js';

const [baseUrl = 'http://127.0.0.1:8080', apiKey = process.env.PEDPLAN_API_KEY] = process.argv.slice(2);
// `auth` is sent as `Authorization: Bearer <key>` on /v1 (leave it out for a server without keys).
const client = createClient({ baseUrl, auth: apiKey });

// One walker in the corridor frame: x across the corridor, the start line at y = -12.
const { data, error } = await plan({
  client,
  body: {
    start: { x: -1.0 },
    goal: { x: -2.0 },
    obstacles: [{ x: -1.2, y: 0.0, radius: 1.0, danger: 0.8 }],
    personality: { preset: 'cautious' },
    planner: 'optimizer',
  },
});
if (error) throw new Error(`${error.title}: ${error.detail}`); // a Problem (RFC 9457)
console.log(`reward ${data.reward.total.toFixed(4)}, clearance ${data.metrics.min_clearance_m?.toFixed(2)} m, ` +
  `arrives after ${data.path[data.path.length - 1]?.t.toFixed(1)} s`);

// A batch in a world frame: the corridor's start line centred at (100, 50),
// walking at 30° from the world's +x; every point in and out is a world point.
const frame: Frame = { origin: { x: 100.0, y: 50.0 }, heading_deg: 30.0 };
const walker = (startX: number, startY: number): PlanRequest => ({
  frame,
  start: { x: startX, y: startY },
  goal: { x: 119.0526, y: 61.0 }, // the goal line's centre, 22 m along the heading
  obstacles: [{ x: 110.39, y: 56.0, radius: 1.0, danger: 0.8 }], // on the centre line, 12 m in
});
const batch = await planBatch({ client, body: { queries: [walker(100.0, 50.0), walker(100.5, 49.134)] } });
if (batch.error) throw new Error(`${batch.error.title}: ${batch.error.detail}`);
for (const [i, r] of batch.data.results.entries()) {
  console.log(`walker ${i}: ${r.path.map((p) => `(${p.x.toFixed(2)}, ${p.y.toFixed(2)})`).join(' ')}`);
}
