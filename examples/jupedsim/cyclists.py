"""A crowd among crossing cyclists and a cart, planned in space and time, walked in JuPedSim.

Against the same crowd on plans blind to motion and on JuPedSim's own routing.

Usage: cyclists.py BASE_URL [--agents 120] [--planner auto|policy|optimizer]
                            [--out DIR] [--seed 1] [--entry-gap 1.0 2.0]
                            [--waypoint-stages] [--check]

The corridor of crowd.py (10 m x 22 m, standing in the world at 35 degrees) with
two of its static obstacles (the open manhole and the scaffolding), and things
that move: a stream of cyclists crossing the corridor along a line across it
(one every 3-4 s, 4-5 m/s, felt radius 1.5 m, danger 0.9) and a cart coming
down the corridor (1 m/s, felt radius 1.2 m, danger 0.7). JuPedSim cannot move
geometry, so they are ghosts to it: this program computes where each one is at
every step (centre at clock 0 plus clock time times velocity, docs/model.md
§10.4), in the simulator's clock, which is pedplan's clock.

Each pedestrian is planned once, for its entry: `depart_s` is its entry time and
the query holds the static obstacles and the moving ones that can meet it while
it is in the corridor (`can_meet`), all in the simulator's world frame, in one
`POST /v1/plan/batch` through the Python SDK generated from openapi/openapi.json.
With `--planner auto` (the default) it plans with the policy when the server's
default model is trained and reads motion (its card's `moving_obstacles`), else
with the optimiser. A policy query with more obstacles that count (danger > 0;
moving ones only when they can reach the corridor while the walker may be in
it, §10.4) than the model takes (its card's `max_obstacles`) is planned by the
optimiser (`"planner": "optimizer"` on that query); the program says how many.

The same crowd (same entries, same speeds, same exits) walks three times:

1. on the space-time plans;
2. on plans told only the static obstacles (one more batch, same planner);
3. on JuPedSim's own routing (an exit stage alone), blind to every danger.

A planned agent walks its path (crowd.py's waypoints, out of the holes) in a
direct steering stage whose target is a point just ahead of the agent on its
path (`Follower`), at its personality's `speed_mps` in JuPedSim's
collision-free speed model; near its goal it switches to the exit stage. A plan
timed to a tenth of a second must be walked to a few centimetres, and waypoint
stages cut corners (crowd.py's 0.6 m switching distance).

It measures person-seconds inside the moving danger zones (at every recorded
step, the agents within the felt radius of where each ghost is at that time)
and inside the static ones, exits and mean walking time, and draws the three
crowds with the cyclists' and the cart's tracks, and each agent's timing at the
cyclists' line.

Writes to DIR (default `target/jupedsim/cyclists`): `spacetime.sqlite`,
`static.sqlite`, `baseline.sqlite` (JuPedSim's SQLite trajectory writer),
`cyclists.png`, `summary.md` and `summary.json`. With `--check` it exits non-zero
unless every agent of the three crowds reached its exit and the space-time
crowd spent at most half the person-seconds inside the moving danger zones of
each of the other two.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import random
import sys
import time

import jupedsim as jps
import numpy as np

sys.dont_write_bytecode = True  # no __pycache__ beside the example for `import crowd`
import crowd as C  # noqa: E402  the corridor in the world, the waypoint rules (same folder)
import matplotlib.pyplot as plt  # noqa: E402  (crowd.py selected the Agg backend)

from pedplan_client import Client  # noqa: E402
from pedplan_client.api.planning import plan_batch  # noqa: E402
from pedplan_client.api.reference import list_models, list_personalities  # noqa: E402
from pedplan_client.models import (  # noqa: E402
    BatchRequest,
    BatchResponse,
    Frame,
    Goal,
    Obstacle,
    Personality,
    PlannerKind,
    PlanRequest,
    Problem,
    Start,
    Velocity,
    WalkingSide,
    WorldPoint,
)

# --- The scene ----------------------------------------------------------------

#: crowd.py's manhole and scaffolding; its puddle (danger 0.15) is left out, so
#: that a policy query keeps room for moving obstacles within the model's four.
STATIC = [o for o in C.OBSTACLES if o["name"] in ("open manhole", "scaffolding")]

#: The cyclists: a stream crossing the corridor along y = CROSS_Y (corridor frame),
#: from the walkers' right to their left.
CROSS_Y = 4.5
CYCLIST_RADIUS_M = 1.5
CYCLIST_DANGER = 0.9
CYCLIST_SPEED_MPS = (4.0, 5.0)
CYCLIST_GAP_S = (3.0, 4.0)
#: Clock time at which the first cyclist crosses the corridor's centre line.
CYCLIST_FIRST_S = 6.0
#: The stream runs until this long after the last entry.
CYCLIST_TAIL_S = 40.0

#: The cart: down the corridor at x = CART_X, its centre on the goal line at
#: clock CART_GOAL_LINE_S.
CART_X = -1.2
CART_RADIUS_M = 1.2
CART_DANGER = 0.7
CART_SPEED_MPS = 1.0
CART_GOAL_LINE_S = 8.0

#: `can_meet`: a walker's progress along the corridor is at most its speed and at
#: least its speed / PATH_FACTOR (about the corridor's length, no planned path is
#: that much longer than its progress; `planned_exposure` counts the plans that
#: meet a moving obstacle not sent with them), and a moving obstacle must come
#: within its radius plus MEET_MARGIN_M of that region.
PATH_FACTOR = 1.3
MEET_MARGIN_M = 0.5
#: A pedestrian's spot on the start line is kept free (no one within SPOT_M
#: across who entered less than SPOT_S before), so that every agent enters at its
#: planned depart_s instead of waiting for room.
SPOT_M, SPOT_S = 0.8, 1.5
#: Seconds between two entries (--entry-gap): a sparser crowd than crowd.py's
#: 0.25-0.65 s, since a walker held up behind a slower one misses its gap.
ENTRY_GAP_S = (1.0, 2.0)
#: A planned agent steers at the point of its path this far ahead of its own
#: progress along it, metres (a direct steering stage, see `Follower`).
LOOKAHEAD_M = 0.05
#: Samples per leg when measuring a plan against the moving obstacles: pedplan
#: scores 20 per segment (docs/model.md §10.4); 200 see what falls between them.
FINE_SAMPLES = 200
#: Every recorded step (the SQLite writer's every 4th iteration of 0.01 s).
SAMPLE_EVERY = 4
#: The space-time crowd must spend at most this share of the others' person-seconds
#: inside the moving danger zones (--check).
CHECK_RATIO = 0.5
#: pedplan's window for a moving obstacle that counts (docs/model.md §10.4): the
#: longest any path can last, 11·√104 m, at the walker's speed.
LONGEST_PATH_M = 11.0 * math.sqrt(104.0)


def world_vector(vx: float, vy: float) -> tuple[float, float]:
    """A corridor-frame velocity as a world vector (rotation alone, §10.4)."""
    f, r = C.heading()
    return (vx * r[0] + vy * f[0], vx * r[1] + vy * f[1])


def make_ghosts(seed: int, until_s: float) -> list[dict]:
    """The cyclists (a stream up to clock `until_s`) and the cart, each with its
    centre at clock 0 and its velocity in the corridor frame."""
    rng = random.Random(seed * 7919 + 17)
    ghosts = []
    t = CYCLIST_FIRST_S
    k = 0
    while t <= until_s:
        u = round(rng.uniform(*CYCLIST_SPEED_MPS), 2)
        # Crossing x = 0 at clock t, moving towards -x: far off to the right at clock 0.
        ghosts.append({"name": f"cyclist {k + 1}", "kind": "cyclist", "x0": u * t, "y0": CROSS_Y,
                       "vx": -u, "vy": 0.0, "radius": CYCLIST_RADIUS_M, "danger": CYCLIST_DANGER,
                       "crosses_s": round(t, 2)})
        k += 1
        t = round(t + rng.uniform(*CYCLIST_GAP_S), 2)
    ghosts.append({"name": "cart", "kind": "cart", "x0": CART_X,
                   "y0": 10.0 + CART_SPEED_MPS * CART_GOAL_LINE_S, "vx": 0.0, "vy": -CART_SPEED_MPS,
                   "radius": CART_RADIUS_M, "danger": CART_DANGER})
    for g in ghosts:
        g["world0"] = C.to_world(g["x0"], g["y0"])
        g["world_v"] = world_vector(g["vx"], g["vy"])
    return ghosts


def ghost_at(g: dict, t):
    """Corridor-frame centre(s) at clock time(s) t."""
    return g["x0"] + np.asarray(t) * g["vx"], g["y0"] + np.asarray(t) * g["vy"]


def dist_to_box(x, y, y_lo, y_hi):
    """Distance from (x, y) to the box [-5, 5] x [y_lo, y_hi] (arrays)."""
    dx = np.maximum(0.0, np.abs(x) - 5.0)
    dy = np.maximum(0.0, np.maximum(y_lo - y, y - y_hi))
    return np.hypot(dx, dy)


def can_meet(g: dict, depart: float, speed: float) -> bool:
    """Whether a moving obstacle can come near a walker leaving at `depart` while it
    is in the corridor: the walker has made at least speed·τ/PATH_FACTOR and at
    most speed·τ of progress along the corridor τ seconds after leaving."""
    t = np.arange(depart, depart + PATH_FACTOR * 22.0 / speed + 0.05, 0.05)
    prog = speed * (t - depart)
    y_hi = np.minimum(10.0, -12.0 + prog)
    y_lo = np.minimum(10.0, -12.0 + prog / PATH_FACTOR)
    x, y = ghost_at(g, t)
    return bool(np.any(dist_to_box(x, y, y_lo, y_hi) < g["radius"] + MEET_MARGIN_M))


def counts_for_pedplan(g: dict, depart: float, speed: float) -> bool:
    """docs/model.md §10.4: a moving obstacle counts (against max_obstacles) unless it
    cannot come within its radius of the corridor while the walker may be in it."""
    t = np.arange(depart, depart + LONGEST_PATH_M / speed + 0.01, 0.01)
    x, y = ghost_at(g, t)
    return bool(np.any(dist_to_box(x, y, -12.0, 10.0) <= g["radius"])) and g["danger"] > 0


def make_crowd(n: int, seed: int, speeds: dict[str, float], ghosts: list[dict],
               gap: tuple[float, float] = ENTRY_GAP_S) -> list[dict]:
    """crowd.py's crowd (presets, sides), entering every `gap` seconds, with each
    start spot kept free (SPOT_M, SPOT_S) and no one entering inside a moving obstacle."""
    rng = random.Random(seed)
    people = []
    t = 0.0
    for i in range(n):
        preset = C.PRESETS[i % len(C.PRESETS)] if i < len(C.PRESETS) else rng.choice(C.PRESETS)
        side = "right" if preset == "keep_right" else rng.choice(["left", "right"])
        sign = -1.0 if side == "left" else 1.0
        for _ in range(200):
            start_x = round(sign * rng.uniform(0.6, 4.2), 3)
            if all(abs(start_x - q["start_x"]) > SPOT_M or t - q["entry_s"] > SPOT_S for q in people):
                break
        goal_x = round(sign * rng.uniform(0.6, 4.2), 3)
        entry = t
        # Nobody steps onto the start line inside a ghost's felt radius: wait for it.
        while any(math.hypot(start_x - gx, -12.0 - gy) <= g["radius"] + C.AGENT_RADIUS_M
                  for g in ghosts for gx, gy in [ghost_at(g, entry)]):
            entry += 0.1
        people.append({"index": i, "preset": preset, "side": side, "start_x": start_x,
                       "goal_x": goal_x, "entry_s": round(entry, 2), "speed_mps": speeds[preset]})
        t += rng.uniform(*gap)
    return people


# --- Planning -----------------------------------------------------------------------


def plan(client: Client, people: list[dict], ghosts: list[dict], planner: str,
         max_obstacles: int | None, moving: bool) -> dict:
    """One batch in the world frame. With `moving`, each query holds the moving
    obstacles that can meet its walker; a policy query with more counting obstacles
    than `max_obstacles` goes to the optimiser."""
    frame = Frame(origin=WorldPoint(x=C.ORIGIN[0], y=C.ORIGIN[1]), heading_deg=C.HEADING_DEG)
    statics = []
    for o in STATIC:
        wx, wy = C.to_world(o["x"], o["y"])
        statics.append(Obstacle(x=wx, y=wy, radius=o["radius"], danger=o["danger"]))
    queries, sent, planners = [], [], []
    for p in people:
        these = [k for k, g in enumerate(ghosts) if moving and can_meet(g, p["entry_s"], p["speed_mps"])]
        obstacles = statics + [
            Obstacle(x=ghosts[k]["world0"][0], y=ghosts[k]["world0"][1], radius=ghosts[k]["radius"],
                     danger=ghosts[k]["danger"],
                     velocity=Velocity(x=ghosts[k]["world_v"][0], y=ghosts[k]["world_v"][1]))
            for k in these
        ]
        if len(obstacles) > 16:
            raise SystemExit(f"pedestrian {p['index']}: {len(obstacles)} obstacles, more than a query takes (16)")
        counting = sum(1 for o in STATIC if o["danger"] > 0) + sum(
            1 for k in these if counts_for_pedplan(ghosts[k], p["entry_s"], p["speed_mps"]))
        mine = planner
        if planner == "policy" and max_obstacles is not None and counting > max_obstacles:
            mine = "optimizer"
        sx, sy = C.to_world(p["start_x"], -12.0)
        gx, gy = C.to_world(p["goal_x"], 10.0)
        queries.append(PlanRequest(
            frame=frame, start=Start(x=sx, y=sy), goal=Goal(x=gx, y=gy), obstacles=obstacles,
            personality=Personality(preset=p["preset"], walking_side=WalkingSide(p["side"])),
            depart_s=p["entry_s"], planner=PlannerKind(mine)))
        sent.append(these)
        planners.append(mine)
    started = time.perf_counter()
    answer = plan_batch.sync(client=client, body=BatchRequest(queries=queries))
    took = time.perf_counter() - started
    if isinstance(answer, Problem):
        raise SystemExit(f"pedplan refused the batch: {answer.detail} {answer.errors}")
    assert isinstance(answer, BatchResponse), answer
    for r, mine in zip(answer.results, planners):
        assert r.planner.value == mine, (r.planner, mine)
    fell_back = sum(1 for m in planners if m != planner)
    moving_counts = [len(s) for s in sent]
    label = "space-time" if moving else "static-only"
    print(f"{label}: planned {len(queries)} pedestrians in one batch, {took * 1e3:.0f} ms round trip; "
          + (f"{fell_back} of {len(queries)} fell back to the optimiser (more than {max_obstacles} counting obstacles); "
             if planner == "policy" else f"all with the {planner}; ")
          + (f"moving obstacles per query: mean {np.mean(moving_counts):.2f}, max {max(moving_counts)}" if moving else ""))
    return {"paths": [r.path for r in answer.results], "sent": sent, "planners": planners,
            "fell_back": fell_back, "round_trip_s": took, "moving_per_query": moving_counts}


def plan_samples(path_world, n_per_leg: int = 20):
    """A planned path as (corridor x, y, clock t) samples, times linear along each leg."""
    pts = [(*C.to_corridor(q.x, q.y), q.t) for q in path_world]
    out = []
    for (ax, ay, at), (bx, by, bt) in zip(pts, pts[1:]):
        for j in range(n_per_leg):
            f = j / n_per_leg
            out.append((ax + f * (bx - ax), ay + f * (by - ay), at + f * (bt - at)))
    out.append(pts[-1])
    return np.array(out)


def planned_exposure(plans: dict, ghosts: list[dict], n_per_leg: int) -> tuple[float, int]:
    """Person-seconds inside the moving zones by the plans' own times, and how many
    plans come within the radius of a moving obstacle that was not sent with them."""
    inside, unsent_meetings = 0.0, 0
    for path, sent in zip(plans["paths"], plans["sent"]):
        s = plan_samples(path, n_per_leg)
        dt = np.diff(s[:, 2], append=s[-1, 2])
        for k, g in enumerate(ghosts):
            gx, gy = ghost_at(g, s[:, 2])
            d = np.hypot(s[:, 0] - gx, s[:, 1] - gy)
            inside += float(np.sum(dt[d < g["radius"]]))
            if k not in sent and np.any(d < g["radius"]):
                unsent_meetings += 1
    return inside, unsent_meetings


def plan_time_at(path_world, y: float) -> float:
    pts = [(C.to_corridor(q.x, q.y)[1], q.t) for q in path_world]
    ys, ts = zip(*pts)
    return float(np.interp(y, ys, ts))


# --- Walking it -----------------------------------------------------------------


def route(path_world) -> list[tuple[float, float]]:
    """A planned path as world points for `Follower`: its start, the waypoints of
    crowd.py (nodes pushed out of the holes, detours around them) and its goal."""
    return [(path_world[0].x, path_world[0].y)] + C.waypoints(path_world, STATIC) + [(path_world[-1].x, path_world[-1].y)]


class Follower:
    """Walks an agent along a polyline (corridor points) at its own pace: its target
    is the point LOOKAHEAD_M ahead of its progress, the arc length of its position's
    projection onto the path, which never goes back nor jumps more than a metre."""

    def __init__(self, pts: list[tuple[float, float]]):
        self.pts = pts
        self.len = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:])]
        self.cum = [0.0]
        for L in self.len:
            self.cum.append(self.cum[-1] + L)
        self.seg, self.s = 0, 0.0

    def advance(self, x: float, y: float) -> None:
        best = None
        for k in range(self.seg, min(self.seg + 3, len(self.len))):
            (ax, ay), (bx, by) = self.pts[k], self.pts[k + 1]
            vx, vy, L = bx - ax, by - ay, self.len[k]
            f = 0.0 if L == 0 else max(0.0, min(1.0, ((x - ax) * vx + (y - ay) * vy) / (L * L)))
            d2 = (ax + f * vx - x) ** 2 + (ay + f * vy - y) ** 2
            if best is None or d2 < best[0]:
                best = (d2, k, self.cum[k] + f * L)
        _, k, s = best
        if self.s < s <= self.s + 1.0:
            self.s, self.seg = s, k

    def point_at(self, s: float) -> tuple[float, float]:
        k = self.seg
        while k < len(self.len) - 1 and self.cum[k + 1] < s:
            k += 1
        f = 0.0 if self.len[k] == 0 else min(1.0, (s - self.cum[k]) / self.len[k])
        (ax, ay), (bx, by) = self.pts[k], self.pts[k + 1]
        return ax + f * (bx - ax), ay + f * (by - ay)

    def remaining(self) -> float:
        return self.cum[-1] - self.s


def simulate(people: list[dict], routes: list | None, ghosts: list[dict], sqlite: pathlib.Path,
             waypoint_stages: bool = False) -> dict:
    """Walks the crowd along `routes` (world points from start to goal, out of the
    holes), or with JuPedSim's routing when None; measures the moving and the static
    danger zones at every recorded step.

    A routed agent walks its route in a direct steering stage (`Follower`), then,
    LOOKAHEAD_M before its goal, switches to a journey of its exit stage alone: the
    journey every baseline agent has from the start. With `waypoint_stages` it walks
    crowd.py's journey instead: a waypoint stage per point, then its exit stage."""
    area = C.walkable_area(STATIC)
    sqlite.unlink(missing_ok=True)
    sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(), geometry=area, dt=C.DT_S,
                         trajectory_writer=jps.SqliteTrajectoryWriter(output_file=sqlite,
                                                                     every_nth_frame=SAMPLE_EVERY))
    exits = []
    for p in people:
        exit_id = sim.add_exit_stage(C.exit_polygon(p["goal_x"]))
        exits.append((sim.add_journey(jps.JourneyDescription([exit_id])), exit_id))
    if routes is not None and not waypoint_stages:
        steer_id = sim.add_direct_steering_stage()
        steer_journey = sim.add_journey(jps.JourneyDescription([steer_id]))
    staged = []
    if routes is not None and waypoint_stages:
        for i, p in enumerate(people):
            chain = [sim.add_waypoint_stage(w, C.WAYPOINT_DISTANCE_M) for w in routes[i][1:-1]] + [exits[i][1]]
            journey = jps.JourneyDescription(chain)
            for a, b in zip(chain, chain[1:]):
                journey.set_transition_for_stage(a, jps.Transition.create_fixed_transition(b))
            staged.append((sim.add_journey(journey), chain[0]))
    followers: dict[int, Follower] = {}  # agent id -> its path, while it steers
    pending = sorted(range(len(people)), key=lambda i: people[i]["entry_s"])
    agent_of, entered, exited = {}, {}, {}
    traces = {i: [] for i in range(len(people))}  # (world x, world y, clock t, inside a moving zone)
    static_s = [0.0] * len(STATIC)
    ghost_s = [0.0] * len(ghosts)
    hit_agents = set()
    agent_moving_s = [0.0] * len(people)
    static_c = np.array([C.to_world(o["x"], o["y"]) for o in STATIC])
    static_r = np.array([o["radius"] for o in STATIC])
    ghost_r = np.array([g["radius"] for g in ghosts])
    g0 = np.array([g["world0"] for g in ghosts])
    gv = np.array([g["world_v"] for g in ghosts])
    step_s = SAMPLE_EVERY * C.DT_S
    while (pending or sim.agent_count() > 0) and sim.elapsed_time() < C.MAX_TIME_S:
        now = sim.elapsed_time()
        still = []
        for i in pending:
            p = people[i]
            pos = C.to_world(p["start_x"], -12.0)
            if p["entry_s"] <= now + 1e-9 and not list(sim.agents_in_range(pos, 2.0 * C.AGENT_RADIUS_M + 0.05)):
                jid, sid = exits[i] if routes is None else staged[i] if waypoint_stages else (steer_journey, steer_id)
                aid = sim.add_agent(jps.CollisionFreeSpeedModelAgentParameters(
                    position=pos, journey_id=jid, stage_id=sid, desired_speed=p["speed_mps"],
                    radius=C.AGENT_RADIUS_M))
                agent_of[aid] = i
                entered[i] = now
                if routes is not None and not waypoint_stages:
                    followers[aid] = Follower([C.to_corridor(*w) for w in routes[i]])
            else:
                still.append(i)
        pending = still
        for aid, follow in list(followers.items()):
            agent = sim.agent(aid)
            follow.advance(*C.to_corridor(*agent.position))
            if follow.remaining() <= LOOKAHEAD_M:
                sim.switch_agent_journey(aid, *exits[agent_of[aid]])
                del followers[aid]
            else:
                x, y = C.push_out(*follow.point_at(follow.s + LOOKAHEAD_M), STATIC)
                agent.target = C.to_world(x, y)
        sim.iterate()
        t = sim.elapsed_time()
        for aid in sim.removed_agents():
            exited[agent_of[aid]] = t
        if sim.iteration_count() % SAMPLE_EVERY == 0 and sim.agent_count() > 0:
            agents = list(sim.agents())
            pos = np.array([a.position for a in agents])
            ds = np.linalg.norm(pos[:, None, :] - static_c[None, :, :], axis=2) < static_r[None, :]
            for k in range(len(STATIC)):
                static_s[k] += step_s * int(ds[:, k].sum())
            gpos = g0 + t * gv
            dg = np.linalg.norm(pos[:, None, :] - gpos[None, :, :], axis=2) < ghost_r[None, :]
            counts = dg.sum(axis=0)
            for k in np.nonzero(counts)[0]:
                ghost_s[k] += step_s * int(counts[k])
            per_agent = dg.sum(axis=1)
            for a, (x, y), hits in zip(agents, pos, per_agent):
                i = agent_of[a.id]
                traces[i].append((float(x), float(y), t, bool(hits)))
                if hits:
                    hit_agents.add(i)
                    agent_moving_s[i] += step_s * int(hits)
    walking = [exited[i] - entered[i] for i in exited]
    delays = [entered[i] - people[i]["entry_s"] for i in entered]
    cyclist_s = sum(s for s, g in zip(ghost_s, ghosts) if g["kind"] == "cyclist")
    cart_s = sum(s for s, g in zip(ghost_s, ghosts) if g["kind"] == "cart")
    return {
        "agents": len(people),
        "exited": len(exited),
        "mean_walking_time_s": sum(walking) / len(walking) if walking else math.nan,
        "sim_time_s": sim.elapsed_time(),
        "max_entry_delay_s": max(delays) if delays else 0.0,
        "moving_person_seconds": cyclist_s + cart_s,
        "cyclists_person_seconds": cyclist_s,
        "cart_person_seconds": cart_s,
        "agents_in_a_moving_zone": len(hit_agents),
        "agent_moving_person_seconds": agent_moving_s,
        "static": [{"name": o["name"], "danger": o["danger"], "radius_m": o["radius"],
                    "person_seconds_inside": static_s[k]} for k, o in enumerate(STATIC)],
        "traces": traces,
    }


def crossing_times(run: dict) -> dict[int, tuple[float, float]]:
    """Each agent's (corridor x, clock t) where it first crossed the cyclists' line."""
    out = {}
    for i, trace in run["traces"].items():
        prev = None
        for x, y, t, _ in trace:
            cx, cy = C.to_corridor(x, y)
            if prev is not None and prev[1] < CROSS_Y <= cy:
                f = (CROSS_Y - prev[1]) / (cy - prev[1])
                out[i] = (prev[0] + f * (cx - prev[0]), prev[2] + f * (t - prev[2]))
                break
            prev = (cx, cy, t)
    return out


# --- Output -----------------------------------------------------------------------


def draw(runs: dict[str, dict], people: list[dict], ghosts: list[dict], png: pathlib.Path) -> None:
    area = C.walkable_area(STATIC)
    colours = dict(zip(C.PRESETS, ["tab:blue", "tab:green", "tab:purple", "tab:red", "tab:orange"]))
    run_colours = ["tab:blue", "tab:orange", "tab:gray"]
    fig = plt.figure(figsize=(7 * len(runs), 10.0))
    grid = fig.add_gridspec(2, len(runs), height_ratios=[6, 3.4])
    axes = [fig.add_subplot(grid[0, k]) for k in range(len(runs))]
    for ax in axes[1:]:
        ax.sharex(axes[0])
        ax.sharey(axes[0])
    for ax, (label, run) in zip(axes, runs.items()):
        ax.fill(*area.exterior.xy, color="0.93", zorder=0)
        ax.plot(*area.exterior.xy, color="0.3", lw=1)
        for hole in area.interiors:
            ax.fill(*hole.xy, color="black", zorder=3)
        for o in STATIC:
            ax.add_patch(plt.Circle(C.to_world(o["x"], o["y"]), o["radius"],
                                    color=plt.cm.Reds(0.25 + 0.75 * o["danger"]), alpha=0.45, zorder=1))
            ax.annotate(f'{o["name"]}\ndanger {o["danger"]}', C.to_world(o["x"] + o["radius"] + 0.2, o["y"]),
                        fontsize=7, zorder=4)
        # The cyclists' track: their line, and the band their felt radius sweeps.
        band = C.corridor_polygon(-9.0, 9.0, CROSS_Y - CYCLIST_RADIUS_M, CROSS_Y + CYCLIST_RADIUS_M)
        ax.fill(*band.exterior.xy, color="gold", alpha=0.25, zorder=1)
        a, b = C.to_world(9.0, CROSS_Y), C.to_world(-9.0, CROSS_Y)
        ax.annotate("", xy=b, xytext=a, arrowprops={"arrowstyle": "->", "color": "darkgoldenrod", "lw": 1.2}, zorder=4)
        n_cyc = sum(1 for g in ghosts if g["kind"] == "cyclist")
        ax.annotate(f"{n_cyc} cyclists, one every 3-4 s\n4-5 m/s, radius {CYCLIST_RADIUS_M} m, danger {CYCLIST_DANGER}",
                    C.to_world(6.2, CROSS_Y + 1.8), fontsize=7, color="darkgoldenrod", zorder=4)
        # The cart's track down the corridor.
        band = C.corridor_polygon(CART_X - CART_RADIUS_M, CART_X + CART_RADIUS_M, -12.0 - C.ENTRY_M, 10.0 + C.EXIT_M)
        ax.fill(*band.exterior.xy, color="tab:cyan", alpha=0.15, zorder=1)
        ax.annotate("", xy=C.to_world(CART_X, -12.5), xytext=C.to_world(CART_X, 10.5),
                    arrowprops={"arrowstyle": "->", "color": "teal", "lw": 1.0, "ls": "--"}, zorder=4)
        ax.annotate(f"cart, {CART_SPEED_MPS} m/s\nradius {CART_RADIUS_M} m, danger {CART_DANGER}",
                    C.to_world(CART_X + 0.3, 9.0), fontsize=7, color="teal", zorder=4)
        for i, trace in run["traces"].items():
            if len(trace) > 1:
                xs, ys = [q[0] for q in trace], [q[1] for q in trace]
                ax.plot(xs, ys, color=colours[people[i]["preset"]], lw=0.6, alpha=0.6, zorder=2)
                hx = [q[0] for q in trace if q[3]]
                hy = [q[1] for q in trace if q[3]]
                if hx:
                    ax.scatter(hx, hy, s=2, color="red", zorder=5)
        ax.plot(*zip(C.to_world(-5, -12), C.to_world(5, -12)), "k--", lw=0.8)
        ax.plot(*zip(C.to_world(-5, 10), C.to_world(5, 10)), "k--", lw=0.8)
        ax.set_title(f"{label}\n{run['exited']}/{run['agents']} exited, {run['moving_person_seconds']:.1f} person-s "
                     f"in moving zones (red)", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlabel("world x (m)")
    axes[0].set_ylabel("world y (m)")
    handles = [plt.Line2D([], [], color=c, label=p) for p, c in colours.items()]
    handles.append(plt.Line2D([], [], color="red", marker=".", ls="", label="inside a moving zone"))
    axes[-1].legend(handles=handles, loc="lower right", fontsize=8, title="preset")

    # Timing at the cyclists' line: when each agent crossed it, against the cyclist
    # whose centre passed that point nearest in time (negative: the agent was ahead).
    st = fig.add_subplot(grid[1, :])
    cyclists = [g for g in ghosts if g["kind"] == "cyclist"]
    u = float(np.mean([-g["vx"] for g in cyclists]))
    v = next((p["speed_mps"] for p in people if p["preset"] == "default"), 1.34)
    meet = CYCLIST_RADIUS_M * math.hypot(u, v) / (u * v)
    st.axvspan(-meet, meet, color="gold", alpha=0.25, lw=0,
               label=f"a straight walker at {v} m/s meets the cyclist (|Δ| < {meet:.2f} s at {u:.1f} m/s)")
    st.axvspan(-CYCLIST_RADIUS_M / u, CYCLIST_RADIUS_M / u, color="gold", alpha=0.6, lw=0,
               label="inside the cyclist's radius on the line itself")
    for row, ((label, run), colour, marker) in enumerate(zip(runs.items(), run_colours, ["o", "s", "^"])):
        offsets = []
        for x, t in crossing_times(run).values():
            offsets.append(min((t - (g["x0"] - x) / -g["vx"] for g in cyclists), key=abs))
        jitter = np.random.default_rng(row).uniform(-0.25, 0.25, len(offsets))
        st.scatter(offsets, row + jitter, s=16, color=colour, marker=marker, zorder=3, alpha=0.85)
    st.set_yticks(range(len(runs)), list(runs))
    st.set_ylim(len(runs) - 0.5, -1.2)
    st.set_xlim(-2.5, 2.5)
    st.set_xlabel("Δ: time the agent crossed the cyclists' line minus the time a cyclist's centre passed that point (s)")
    st.set_title(f"Each agent at the cyclists' line (y = {CROSS_Y} m), timed against the nearest cyclist", fontsize=10)
    st.legend(loc="upper center", fontsize=8, ncols=2)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def table(runs: dict[str, dict]) -> str:
    names = list(runs)
    rows = [
        ("agents that reached their exit", lambda r: f"{r['exited']} / {r['agents']}"),
        ("mean walking time (s)", lambda r: f"{r['mean_walking_time_s']:.2f}"),
        ("**person-seconds inside the moving danger zones**", lambda r: f"**{r['moving_person_seconds']:.1f}**"),
        ("… of them inside a cyclist's", lambda r: f"{r['cyclists_person_seconds']:.1f}"),
        ("… of them inside the cart's", lambda r: f"{r['cart_person_seconds']:.1f}"),
    ]
    if any(r.get("policy_planned", {}).get("walkers") and r.get("optimizer_planned", {}).get("walkers")
           for r in runs.values()):
        for kind, who in (("policy", "the policy"), ("optimizer", "the optimiser (fallback)")):
            rows.append((f"… of them by the walkers planned by {who} (walkers: person-seconds)",
                         lambda r, kind=kind: f"{r[kind + '_planned']['walkers']}: {r[kind + '_planned']['moving_person_seconds']:.1f}"
                         if kind + "_planned" in r else "—"))
    rows.append(("agents that were ever inside a moving zone", lambda r: f"{r['agents_in_a_moving_zone']}"))
    for k, o in enumerate(STATIC):
        rows.append((f"person-seconds inside the {o['name']} (danger {o['danger']}, radius {o['radius']} m)",
                     lambda r, k=k: f"{r['static'][k]['person_seconds_inside']:.1f}"))
    rows += [
        ("planned person-seconds inside the moving zones (the plans' own clock)",
         lambda r: f"{r['planned_moving_person_seconds']:.1f}" if "planned_moving_person_seconds" in r else "—"),
        ("… of them seen at pedplan's 20 samples per segment",
         lambda r: f"{r['planned_at_pedplans_samples']:.1f}" if "planned_at_pedplans_samples" in r else "—"),
        ("mean lag behind the plan at the cyclists' line (s)",
         lambda r: f"{r['mean_lag_s']:+.2f}" if r.get("mean_lag_s") is not None else "—"),
    ]
    lines = ["| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    lines += [f"| {head} | " + " | ".join(f(r) for r in runs.values()) + " |" for head, f in rows]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("base_url")
    ap.add_argument("--agents", type=int, default=120)
    ap.add_argument("--planner", choices=["auto", "policy", "optimizer"], default="auto",
                    help="auto: the policy when the server's default model is trained and reads motion "
                         "(its card's moving_obstacles), else the optimiser")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("target/jupedsim/cyclists"))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--entry-gap", type=float, nargs=2, default=list(ENTRY_GAP_S), metavar=("MIN", "MAX"),
                    help="seconds between two entries, drawn uniformly (crowd.py: 0.25 0.65)")
    ap.add_argument("--waypoint-stages", action="store_true",
                    help="walk the plans on crowd.py's waypoint stages instead of the direct steering stage")
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    wall = time.perf_counter()
    gap = tuple(args.entry_gap)

    client = Client(base_url=args.base_url, raise_on_unexpected_status=True, timeout=600.0)
    speeds = {p.name: p.speed_mps for p in list_personalities.sync(client=client).presets}
    listing = list_models.sync(client=client)
    card = next((m.card for m in listing.models if m.id == listing.default_model), None)
    trained = card is not None and card.training.steps > 0
    reads_motion = card is not None and card.moving_obstacles is True
    planner = args.planner
    if planner == "auto":
        planner = "policy" if trained and reads_motion else "optimizer"
        print(f"default model {listing.default_model!r}: "
              + ("none" if card is None else f"{'trained' if trained else 'untrained'}, moving_obstacles "
                 f"{reads_motion}, max_obstacles {card.max_obstacles}") + f": planning with the {planner}")
    max_obstacles = card.max_obstacles if (planner == "policy" and card is not None) else None

    # The crowd's entries come first; the cyclists' stream covers them.
    draft = make_crowd(args.agents, args.seed, speeds, [], gap)
    ghosts = make_ghosts(args.seed, max(p["entry_s"] for p in draft) + CYCLIST_TAIL_S)
    people = make_crowd(args.agents, args.seed, speeds, ghosts, gap)

    spacetime = plan(client, people, ghosts, planner, max_obstacles, moving=True)
    static = plan(client, people, ghosts, planner, max_obstacles, moving=False)
    for plans in (spacetime, static):
        plans["planned_moving_person_seconds"], plans["unsent_meetings"] = planned_exposure(plans, ghosts, FINE_SAMPLES)
        plans["planned_at_samples"], _ = planned_exposure(plans, ghosts, 20)
    print(f"space-time plans meeting a moving obstacle that was not sent with them: {spacetime['unsent_meetings']}")

    runs = {}
    mixed = f"{planner}; the optimiser for {spacetime['fell_back']}" if spacetime["fell_back"] else planner
    for label, name, plans in [(f"space-time plans ({mixed})", "spacetime", spacetime),
                               (f"static-only plans ({planner})", "static", static),
                               ("JuPedSim routing (baseline)", "baseline", None)]:
        started = time.perf_counter()
        routes = None if plans is None else [route(p) for p in plans["paths"]]
        run = simulate(people, routes, ghosts, args.out / f"{name}.sqlite", args.waypoint_stages)
        run["wall_s"] = time.perf_counter() - started
        if plans is not None:
            run["planned_moving_person_seconds"] = plans["planned_moving_person_seconds"]
            run["planned_at_pedplans_samples"] = plans["planned_at_samples"]
            for kind in ("policy", "optimizer"):
                mine = [i for i, m in enumerate(plans["planners"]) if m == kind]
                run[f"{kind}_planned"] = {"walkers": len(mine),
                                          "moving_person_seconds": sum(run["agent_moving_person_seconds"][i] for i in mine)}
            crossed = crossing_times(run)
            lags = [crossed[i][1] - plan_time_at(plans["paths"][i], CROSS_Y) for i in crossed]
            run["mean_lag_s"] = float(np.mean(lags)) if lags else None
            run["max_abs_lag_s"] = float(np.max(np.abs(lags))) if lags else None
        runs[label] = run
        print(f"{label}: simulated {run['sim_time_s']:.1f} s in {run['wall_s']:.1f} s; "
              f"{run['moving_person_seconds']:.1f} person-s in moving zones; max entry delay {run['max_entry_delay_s']:.2f} s")

    draw(runs, people, ghosts, args.out / "cyclists.png")
    md = table(runs)
    print(md)
    (args.out / "summary.md").write_text(md + "\n")
    summary = {k: {kk: vv for kk, vv in v.items() if kk != "traces"} for k, v in runs.items()}
    summary["_setup"] = {
        "agents": args.agents, "seed": args.seed, "planner": planner, "entry_gap_s": gap,
        "walk": "waypoint stages" if args.waypoint_stages else "direct steering",
        "model": listing.default_model, "max_obstacles": max_obstacles,
        "fell_back_to_optimizer": spacetime["fell_back"],
        "round_trip_s": {"spacetime": spacetime["round_trip_s"], "static": static["round_trip_s"]},
        "moving_obstacles_per_query": {"mean": float(np.mean(spacetime["moving_per_query"])),
                                       "max": max(spacetime["moving_per_query"])},
        "spacetime_plans_meeting_unsent": spacetime["unsent_meetings"],
        "origin": C.ORIGIN, "heading_deg": C.HEADING_DEG, "static": STATIC,
        "ghosts": [{k: v for k, v in g.items()} for g in ghosts], "speeds_mps": speeds,
        "wall_s": time.perf_counter() - wall,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {args.out}/spacetime.sqlite, static.sqlite, baseline.sqlite, cyclists.png, summary.md, summary.json "
          f"({time.perf_counter() - wall:.1f} s)")

    if args.check:
        ours, *others = list(runs.items())
        failures = []
        for label, run in runs.items():
            if run["exited"] != run["agents"]:
                failures.append(f"{label}: only {run['exited']} of {run['agents']} agents reached their exit")
        for label, run in others:
            if not ours[1]["moving_person_seconds"] <= CHECK_RATIO * run["moving_person_seconds"]:
                failures.append(f"{ours[0]} spent {ours[1]['moving_person_seconds']:.1f} person-s in the moving zones, "
                                f"more than {CHECK_RATIO} x the {run['moving_person_seconds']:.1f} of {label}")
        if failures:
            raise SystemExit("JuPedSim moving check FAILED: " + "; ".join(failures))
        print("JuPedSim moving check passed: every agent exited in all three runs; "
              f"{ours[1]['moving_person_seconds']:.1f} person-s in the moving zones <= {CHECK_RATIO} x "
              + " and ".join(f"{r['moving_person_seconds']:.1f}" for _, r in others))


if __name__ == "__main__":
    main()
