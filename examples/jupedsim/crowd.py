"""A crowd planned by pedplan and walked in JuPedSim, against JuPedSim's own routing.

Usage: crowd.py BASE_URL [--agents 120] [--planner auto|policy|optimizer]
                         [--out DIR] [--seed 1] [--check]

The corridor of pedplan (10 m wide, 22 m from start line to goal line) stands in
the world at an angle, with three obstacles of different danger on the way.
Pedestrians enter over time at the start line, with mixed personality presets
and both walking sides. They are planned in one `POST /v1/plan/batch` in the
world frame, through the Python SDK generated from `openapi/openapi.json`, and
each walks its planned path in JuPedSim (collision-free speed model) as a
journey of waypoint stages with an exit stage at its goal, at its personality's
`speed_mps`. The same crowd (same entries, same speeds) then walks again with
JuPedSim's own routing: a journey of the exit stage alone, whose way JuPedSim's
routing engine finds through the walkable area. The routing engine knows the
geometry but not the danger.

What an obstacle is here: its physical object is a small hole in the walkable
area (`body_m`), and its felt radius (`radius`, what pedplan sees) is a disc
around it that anyone may enter. A planned waypoint inside a hole (or closer to
a hole's edge or a wall than an agent's radius plus a margin) is pushed out
radially to the hole's edge plus that clearance (`CLEARANCE_M`); a leg between
two waypoints that would cut through a hole gets one more waypoint, the leg's
point nearest the hole pushed out the same way. JuPedSim refuses waypoints in
holes, and an agent heading for a point behind an object would slide along it.

Writes to DIR (default `target/jupedsim`): `pedplan.sqlite` and
`baseline.sqlite` (JuPedSim's SQLite trajectory writer), `crowds.png` (both
crowds over the geometry) and `summary.json` / `summary.md` (the table). With
`--check` it exits non-zero unless every agent of both crowds reached its exit
and pedplan's crowd spent fewer person-seconds inside the dangerous obstacles'
radii (danger >= 0.5) than the baseline's.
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
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import shapely  # noqa: E402
from shapely.geometry import Point, Polygon  # noqa: E402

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
    WalkingSide,
    WorldPoint,
)

# --- The world ---------------------------------------------------------------

#: Centre of the corridor's start line in the world, metres, and its walking
#: direction, degrees counter-clockwise from the world's +x (pedplan's frame).
ORIGIN = (40.0, 15.0)
HEADING_DEG = 35.0

#: The obstacles in the corridor frame: centre, felt radius and danger (what
#: pedplan sees) and the radius of the physical object (a hole in JuPedSim).
OBSTACLES = [
    {"name": "open manhole", "x": -2.4, "y": -4.0, "radius": 1.5, "danger": 0.95, "body_m": 0.45},
    {"name": "scaffolding", "x": 2.4, "y": 1.0, "radius": 1.4, "danger": 0.6, "body_m": 0.4},
    {"name": "puddle", "x": -1.5, "y": 5.5, "radius": 1.0, "danger": 0.15, "body_m": 0.3},
]
#: Obstacles this dangerous count for the check.
DANGEROUS = 0.5

#: Walkable aprons before the start line and beyond the goal line, metres.
ENTRY_M, EXIT_M = 1.0, 1.0
AGENT_RADIUS_M = 0.2
#: How far a waypoint stays from a hole's edge or a wall, metres.
CLEARANCE_M = AGENT_RADIUS_M + 0.15
#: An agent moves on to its next waypoint within this distance of it, metres.
WAYPOINT_DISTANCE_M = 0.6
PRESETS = ["default", "law_abiding", "cautious", "hurried", "keep_right"]
DT_S = 0.01
SAMPLE_EVERY = 5  # iterations between metric samples (0.05 s)
MAX_TIME_S = 900.0


def heading():
    h = math.radians(HEADING_DEG)
    return (math.cos(h), math.sin(h)), (math.sin(h), -math.cos(h))


def to_world(x: float, y: float) -> tuple[float, float]:
    """A corridor point in the world (docs/model.md §10: origin + x·r̂ + (y + 12)·f̂)."""
    f, r = heading()
    a = y + 12.0
    return (ORIGIN[0] + x * r[0] + a * f[0], ORIGIN[1] + x * r[1] + a * f[1])


def to_corridor(wx: float, wy: float) -> tuple[float, float]:
    f, r = heading()
    dx, dy = wx - ORIGIN[0], wy - ORIGIN[1]
    return (dx * r[0] + dy * r[1], dx * f[0] + dy * f[1] - 12.0)


def corridor_polygon(x0, x1, y0, y1) -> Polygon:
    return Polygon([to_world(x0, y0), to_world(x1, y0), to_world(x1, y1), to_world(x0, y1)])


def walkable_area(obstacles: list[dict] = OBSTACLES) -> Polygon:
    outer = corridor_polygon(-5.0, 5.0, -12.0 - ENTRY_M, 10.0 + EXIT_M)
    holes = [Point(*to_world(o["x"], o["y"])).buffer(o["body_m"], quad_segs=8) for o in obstacles]
    return outer.difference(shapely.union_all(holes))


def exit_polygon(goal_x: float) -> Polygon:
    """A small exit just past the goal, inside the exit apron."""
    lo, hi = max(goal_x - 0.45, -4.95), min(goal_x + 0.45, 4.95)
    return corridor_polygon(lo, hi, 10.0, 10.0 + 0.8 * EXIT_M)


# --- The crowd ---------------------------------------------------------------


def make_crowd(n: int, seed: int, speeds: dict[str, float]) -> list[dict]:
    """`n` pedestrians: preset, walking side, start and goal (corridor x), entry time."""
    rng = random.Random(seed)
    crowd = []
    t = 0.0
    for i in range(n):
        preset = PRESETS[i % len(PRESETS)] if i < len(PRESETS) else rng.choice(PRESETS)
        side = "right" if preset == "keep_right" else rng.choice(["left", "right"])
        sign = -1.0 if side == "left" else 1.0
        start_x = sign * rng.uniform(0.6, 4.2)
        goal_x = sign * rng.uniform(0.6, 4.2)
        crowd.append(
            {
                "index": i,
                "preset": preset,
                "side": side,
                "start_x": round(start_x, 3),
                "goal_x": round(goal_x, 3),
                "entry_s": round(t, 2),
                "speed_mps": speeds[preset],
            }
        )
        t += rng.uniform(0.25, 0.65)
    return crowd


def plan_crowd(client: Client, crowd: list[dict], planner: PlannerKind) -> list:
    """One batch in the world frame; returns each pedestrian's world path (with `t`)."""
    frame = Frame(origin=WorldPoint(x=ORIGIN[0], y=ORIGIN[1]), heading_deg=HEADING_DEG)
    obstacles = []
    for o in OBSTACLES:
        wx, wy = to_world(o["x"], o["y"])
        obstacles.append(Obstacle(x=wx, y=wy, radius=o["radius"], danger=o["danger"]))
    queries = []
    for p in crowd:
        sx, sy = to_world(p["start_x"], -12.0)
        gx, gy = to_world(p["goal_x"], 10.0)
        queries.append(
            PlanRequest(
                frame=frame,
                start=Start(x=sx, y=sy),
                goal=Goal(x=gx, y=gy),
                obstacles=obstacles,
                personality=Personality(
                    preset=p["preset"], walking_side=WalkingSide(p["side"])
                ),
                planner=planner,
            )
        )
    started = time.perf_counter()
    answer = plan_batch.sync(client=client, body=BatchRequest(queries=queries))
    took = time.perf_counter() - started
    if isinstance(answer, Problem):
        raise SystemExit(f"pedplan refused the batch: {answer.detail} {answer.errors}")
    assert isinstance(answer, BatchResponse), answer
    print(f"planned {len(queries)} pedestrians ({planner.value}) in one batch: {took * 1e3:.0f} ms round trip")
    return [r.path for r in answer.results]


# --- Waypoints that JuPedSim accepts ----------------------------------------------


def push_out(x: float, y: float, obstacles: list[dict] = OBSTACLES) -> tuple[float, float]:
    """A corridor point moved out of every hole (and off the walls) by CLEARANCE_M."""
    for _ in range(4):
        moved = False
        for o in obstacles:
            dx, dy = x - o["x"], y - o["y"]
            d = math.hypot(dx, dy)
            keep = o["body_m"] + CLEARANCE_M
            if d < keep:
                if d < 1e-9:
                    dx, dy, d = -1.0, 0.0, 1.0
                x, y = o["x"] + dx / d * keep, o["y"] + dy / d * keep
                moved = True
        wall = 5.0 - CLEARANCE_M
        if abs(x) > wall:
            x = math.copysign(wall, x)
            moved = True
        if not moved:
            break
    return x, y


def waypoints(path_world, obstacles: list[dict] = OBSTACLES) -> list[tuple[float, float]]:
    """The world waypoints of a planned path: the ten nodes (start and goal are the
    agent's entry and exit), pushed out of holes, with a detour point where a leg
    would cut through one."""
    pts = [to_corridor(p.x, p.y) for p in path_world]
    nodes = [push_out(x, y, obstacles) for (x, y) in pts[1:-1]]
    legs = [pts[0]] + nodes + [pts[-1]]
    out = []
    for a, b in zip(legs, legs[1:]):
        for o in obstacles:
            ax, ay = a
            bx, by = b
            vx, vy = bx - ax, by - ay
            L2 = vx * vx + vy * vy
            s = max(0.0, min(1.0, ((o["x"] - ax) * vx + (o["y"] - ay) * vy) / L2)) if L2 > 0 else 0.0
            cx, cy = ax + s * vx, ay + s * vy
            if 0.0 < s < 1.0 and math.hypot(cx - o["x"], cy - o["y"]) < o["body_m"] + CLEARANCE_M:
                out.append(push_out(cx, cy, obstacles))
        if b is not legs[-1]:
            out.append(b)
    return [to_world(x, y) for (x, y) in out]


# --- Walking it ------------------------------------------------------------------


def simulate(crowd: list[dict], routes: list | None, sqlite: pathlib.Path) -> dict:
    """Walks the crowd: along `routes` (world waypoints per pedestrian), or, when
    None, with JuPedSim's own routing to each exit. Returns the metrics."""
    area = walkable_area()
    sqlite.unlink(missing_ok=True)
    sim = jps.Simulation(
        model=jps.CollisionFreeSpeedModel(),
        geometry=area,
        dt=DT_S,
        trajectory_writer=jps.SqliteTrajectoryWriter(output_file=sqlite),
    )
    journeys = []
    for i, p in enumerate(crowd):
        exit_id = sim.add_exit_stage(exit_polygon(p["goal_x"]))
        stages = []
        if routes is not None:
            stages = [sim.add_waypoint_stage(w, WAYPOINT_DISTANCE_M) for w in routes[i]]
        journey = jps.JourneyDescription(stages + [exit_id])
        chain = stages + [exit_id]
        for a, b in zip(chain, chain[1:]):
            journey.set_transition_for_stage(a, jps.Transition.create_fixed_transition(b))
        journeys.append((sim.add_journey(journey), chain[0]))

    pending = sorted(range(len(crowd)), key=lambda i: crowd[i]["entry_s"])
    agent_of: dict[int, int] = {}
    entered: dict[int, float] = {}
    exited: dict[int, float] = {}
    traces: dict[int, list] = {i: [] for i in range(len(crowd))}
    min_dist = [math.inf] * len(OBSTACLES)
    inside_s = [0.0] * len(OBSTACLES)
    centres = [to_world(o["x"], o["y"]) for o in OBSTACLES]
    while (pending or sim.agent_count() > 0) and sim.elapsed_time() < MAX_TIME_S:
        now = sim.elapsed_time()
        # Enter everyone due whose spot on the start line is free (JuPedSim
        # refuses overlapping agents); the rest wait their turn.
        still = []
        for i in pending:
            p = crowd[i]
            pos = to_world(p["start_x"], -12.0)
            if p["entry_s"] <= now and not list(sim.agents_in_range(pos, 2.0 * AGENT_RADIUS_M + 0.05)):
                jid, sid = journeys[i]
                aid = sim.add_agent(
                    jps.CollisionFreeSpeedModelAgentParameters(
                        position=pos,
                        journey_id=jid,
                        stage_id=sid,
                        desired_speed=p["speed_mps"],
                        radius=AGENT_RADIUS_M,
                    )
                )
                agent_of[aid] = i
                entered[i] = now
            else:
                still.append(i)
        pending = still
        sim.iterate()
        for aid in sim.removed_agents():
            exited[agent_of[aid]] = sim.elapsed_time()
        if sim.iteration_count() % SAMPLE_EVERY == 0:
            for a in sim.agents():
                x, y = a.position
                traces[agent_of[a.id]].append((x, y))
                for k, (ox, oy) in enumerate(centres):
                    d = math.hypot(x - ox, y - oy)
                    min_dist[k] = min(min_dist[k], d)
                    if d < OBSTACLES[k]["radius"]:
                        inside_s[k] += SAMPLE_EVERY * DT_S
    travel = [exited[i] - entered[i] for i in exited]
    return {
        "agents": len(crowd),
        "exited": len(exited),
        "mean_travel_time_s": sum(travel) / len(travel) if travel else math.nan,
        "sim_time_s": sim.elapsed_time(),
        "obstacles": [
            {
                "name": o["name"],
                "danger": o["danger"],
                "radius_m": o["radius"],
                "min_distance_m": min_dist[k],
                "person_seconds_inside": inside_s[k],
            }
            for k, o in enumerate(OBSTACLES)
        ],
        "traces": traces,
    }


# --- Output -----------------------------------------------------------------------


def draw(area: Polygon, runs: dict[str, dict], crowd: list[dict], png: pathlib.Path) -> None:
    colours = dict(zip(PRESETS, ["tab:blue", "tab:green", "tab:purple", "tab:red", "tab:orange"]))
    fig, axes = plt.subplots(1, len(runs), figsize=(7 * len(runs), 7), sharex=True, sharey=True)
    for ax, (label, run) in zip(axes, runs.items()):
        ax.fill(*area.exterior.xy, color="0.93", zorder=0)
        ax.plot(*area.exterior.xy, color="0.3", lw=1)
        for hole in area.interiors:
            ax.fill(*hole.xy, color="black", zorder=3)
        for o in OBSTACLES:
            c = plt.Circle(to_world(o["x"], o["y"]), o["radius"], color=plt.cm.Reds(0.25 + 0.75 * o["danger"]), alpha=0.45, zorder=1)
            ax.add_patch(c)
            ax.annotate(f'{o["name"]}\ndanger {o["danger"]}', to_world(o["x"] + o["radius"] + 0.2, o["y"]), fontsize=7, zorder=4)
        for i, trace in run["traces"].items():
            if len(trace) > 1:
                xs, ys = zip(*trace)
                ax.plot(xs, ys, color=colours[crowd[i]["preset"]], lw=0.6, alpha=0.6, zorder=2)
        ax.plot(*zip(to_world(-5, -12), to_world(5, -12)), "k--", lw=0.8)
        ax.plot(*zip(to_world(-5, 10), to_world(5, 10)), "k--", lw=0.8)
        inside = sum(o["person_seconds_inside"] for o in run["obstacles"] if o["danger"] >= DANGEROUS)
        ax.set_title(f"{label}: {run['exited']}/{run['agents']} exited, {inside:.1f} person-s in dangerous radii", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlabel("world x (m)")
    axes[0].set_ylabel("world y (m)")
    handles = [plt.Line2D([], [], color=c, label=p) for p, c in colours.items()]
    axes[-1].legend(handles=handles, loc="lower right", fontsize=8, title="preset")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def table(runs: dict[str, dict]) -> str:
    names = list(runs)
    lines = ["| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    lines.append("| agents that reached their exit | " + " | ".join(f"{r['exited']} / {r['agents']}" for r in runs.values()) + " |")
    lines.append("| mean travel time (s) | " + " | ".join(f"{r['mean_travel_time_s']:.2f}" for r in runs.values()) + " |")
    for k, o in enumerate(OBSTACLES):
        head = f"{o['name']} (danger {o['danger']}, radius {o['radius']} m)"
        lines.append(f"| {head}: smallest distance to its centre (m) | " + " | ".join(f"{r['obstacles'][k]['min_distance_m']:.2f}" for r in runs.values()) + " |")
        lines.append(f"| {head}: person-seconds inside its radius | " + " | ".join(f"{r['obstacles'][k]['person_seconds_inside']:.1f}" for r in runs.values()) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("base_url")
    ap.add_argument("--agents", type=int, default=120)
    ap.add_argument("--planner", choices=["auto", "policy", "optimizer"], default="auto",
                    help="auto: the policy when the server's default model is trained, else the optimiser")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("target/jupedsim"))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    client = Client(base_url=args.base_url, raise_on_unexpected_status=True, timeout=120.0)
    speeds = {p.name: p.speed_mps for p in list_personalities.sync(client=client).presets}
    planner = args.planner
    if planner == "auto":
        listing = list_models.sync(client=client)
        default = next((m for m in listing.models if m.id == listing.default_model), None)
        trained = default is not None and default.card.training.steps > 0
        planner = "policy" if trained else "optimizer"
        print(f"default model {listing.default_model!r} is {'trained' if trained else 'an untrained fixture'}: planning with the {planner}")
    crowd = make_crowd(args.agents, args.seed, speeds)
    paths = plan_crowd(client, crowd, PlannerKind(planner))
    routes = [waypoints(p) for p in paths]

    runs = {}
    for label, r in [(f"pedplan ({planner})", routes), ("JuPedSim routing (baseline)", None)]:
        started = time.perf_counter()
        name = "pedplan" if r is not None else "baseline"
        runs[label] = simulate(crowd, r, args.out / f"{name}.sqlite")
        print(f"{label}: simulated {runs[label]['sim_time_s']:.1f} s in {time.perf_counter() - started:.1f} s")

    draw(walkable_area(), runs, crowd, args.out / "crowds.png")
    md = table(runs)
    print(md)
    (args.out / "summary.md").write_text(md + "\n")
    summary = {k: {kk: vv for kk, vv in v.items() if kk != "traces"} for k, v in runs.items()}
    summary["_setup"] = {"agents": args.agents, "seed": args.seed, "planner": planner, "origin": ORIGIN,
                         "heading_deg": HEADING_DEG, "obstacles": OBSTACLES, "speeds_mps": speeds}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {args.out}/pedplan.sqlite, baseline.sqlite, crowds.png, summary.md, summary.json")

    if args.check:
        ours, base = list(runs.values())
        failures = []
        for label, run in runs.items():
            if run["exited"] != run["agents"]:
                failures.append(f"{label}: only {run['exited']} of {run['agents']} agents reached their exit")
        danger = lambda run: sum(o["person_seconds_inside"] for o in run["obstacles"] if o["danger"] >= DANGEROUS)
        if not danger(ours) < danger(base):
            failures.append(f"pedplan's crowd spent {danger(ours):.1f} person-s inside the dangerous radii, the baseline {danger(base):.1f}")
        if failures:
            raise SystemExit("JuPedSim check FAILED: " + "; ".join(failures))
        print(f"JuPedSim check passed: every agent exited; {danger(ours):.1f} < {danger(base):.1f} person-s inside the dangerous radii")


if __name__ == "__main__":
    main()
