"""SDK round trip: the Python client generated from openapi/openapi.json
(openapi-python-client) against a live server. Usage: sdk_roundtrip.py BASE_URL [API_KEY].
With API_KEY (a server started with --api-keys-file) every call goes through the
generated AuthenticatedClient, and a call without the key must be a 401 Problem.

Covers one obstacle (the `obstacle` form) and several (`obstacles`, with
`metrics.obstacle_clearances_m` in the request's order, and the 422s of
both forms at once, a bad entry, 17 obstacles and a start inside one).

Every call goes through the generated, typed functions and models; a response
that does not parse into its model fails here.
"""

import math
import sys

from pedplan_client import AuthenticatedClient, Client
from pedplan_client.api.planning import evaluate, plan, plan_batch
from pedplan_client.api.reference import list_models, list_personalities
from pedplan_client.models import (
    BatchRequest,
    BatchResponse,
    EvaluateRequest,
    EvaluateResponse,
    Frame,
    Goal,
    ModelsResponse,
    Obstacle,
    PersonalitiesResponse,
    Personality,
    PlannerKind,
    PlanRequest,
    PlanResponse,
    Point,
    Problem,
    Start,
    Velocity,
    WalkingSide,
    WeightsPatch,
    WorldPoint,
)


def check(cond, what):
    if not cond:
        raise SystemExit(f"SDK round trip FAILED: {what}")
    print(f"ok  {what}")


def main(base_url: str, api_key: str | None = None) -> None:
    if api_key:
        client = AuthenticatedClient(base_url=base_url, token=api_key, raise_on_unexpected_status=True, timeout=60.0)
        anonymous = Client(base_url=base_url, raise_on_unexpected_status=True, timeout=60.0)
        denied = list_models.sync_detailed(client=anonymous)
        check(denied.status_code == 401 and isinstance(denied.parsed, Problem), "without the key: a 401 parsed as Problem")
        check(denied.parsed.type_ == "/problems/unauthorized", "the Problem is /problems/unauthorized")
        check(denied.headers.get("www-authenticate", "").startswith("Bearer"), "WWW-Authenticate starts with Bearer")
    else:
        client = Client(base_url=base_url, raise_on_unexpected_status=True, timeout=60.0)
    obstacle = Obstacle(x=-1.2, y=0.0, radius=1.0, danger=0.8)
    personality = Personality(
        preset="default", weights=WeightsPatch(obstacle=0.2), bias=40.0, walking_side=WalkingSide.LEFT
    )

    def plan_request(planner, sfm):
        return PlanRequest(
            start=Start(x=-1.0, y=-12.0),
            goal=Goal(x=-2.0),
            obstacle=obstacle,
            personality=personality,
            planner=planner,
            sfm=sfm,
        )

    for planner in (PlannerKind.POLICY, PlannerKind.OPTIMIZER):
        r = plan.sync(client=client, body=plan_request(planner, True))
        check(isinstance(r, PlanResponse), f"plan ({planner.value}, sfm) parses as PlanResponse")
        check(len(r.path) == 12 and r.path[0].y == -12.0 and r.path[-1].y == 10.0, f"{planner.value}: 12 points, start to goal")
        check(r.planner == planner, f"{planner.value}: the planner is echoed")
        check(r.sfm is not None and r.sfm.reached_goal in (True, False) and len(r.sfm.path) == 12, f"{planner.value}: the SFM baseline is there")
        comps = r.reward.components
        total = sum(getattr(comps, k).weighted for k in ("shortest_path", "direction_change", "parallel", "walking_side", "boundary", "obstacle"))
        check(abs(total - r.reward.total) < 1e-9 * max(1.0, abs(total)), f"{planner.value}: components sum to the total")
        if planner == PlannerKind.OPTIMIZER:
            optimum = r

    b = plan_batch.sync(
        client=client,
        body=BatchRequest(queries=[plan_request(PlannerKind.POLICY, False), plan_request(PlannerKind.OPTIMIZER, False)] * 3),
    )
    check(isinstance(b, BatchResponse) and len(b.results) == 6, "batch of 6 parses as BatchResponse, in order")
    check([x.planner for x in b.results] == [PlannerKind.POLICY, PlannerKind.OPTIMIZER] * 3, "batch keeps the order of the queries")

    e = evaluate.sync(
        client=client,
        body=EvaluateRequest(
            start=Start(x=-1.0),
            goal=Goal(x=-2.0),
            obstacle=obstacle,
            personality=personality,
            path=[Point(x=p.x, y=p.y) for p in optimum.path],
        ),
    )
    check(isinstance(e, EvaluateResponse), "evaluate parses as EvaluateResponse")
    check(abs(e.reward.total - optimum.reward.total) < 1e-9, "evaluating the optimiser's path gives its reward")
    check([p.t for p in e.path] == [p.t for p in optimum.path], "evaluate answers the path with the plan's times")

    # Times: t_0 = 0, each step its length over the personality's speed.
    steps = [math.hypot(b.x - a.x, b.y - a.y) / 1.34 for a, b in zip(optimum.path, optimum.path[1:])]
    check(optimum.path[0].t == 0 and abs(optimum.path[-1].t - sum(steps)) < 1e-9, "path times at 1.34 m/s")
    check(optimum.sfm.path[0].t == 0 and optimum.sfm.path[-1].t == optimum.sfm.trajectory[-1].t, "SFM path times: 0 to the walk's end")

    # The world frame: the corridor at 30° with its start line centred at (100, 50).
    h = math.radians(30.0)
    f, rt = (math.cos(h), math.sin(h)), (math.sin(h), -math.cos(h))
    world = lambda x, y: (100.0 + x * rt[0] + (y + 12) * f[0], 50.0 + x * rt[1] + (y + 12) * f[1])
    frame = Frame(origin=WorldPoint(x=100.0, y=50.0), heading_deg=30.0)
    ox, oy = world(obstacle.x, obstacle.y)
    sx, sy = world(-1.0, -12.0)
    gx, gy = world(-2.0, 10.0)
    w = plan.sync(client=client, body=PlanRequest(
        frame=frame, start=Start(x=sx, y=sy), goal=Goal(x=gx, y=gy),
        obstacle=Obstacle(x=ox, y=oy, radius=obstacle.radius, danger=obstacle.danger),
        personality=Personality(preset="hurried", speed_mps=2.0), planner=PlannerKind.OPTIMIZER))
    check(isinstance(w, PlanResponse), "a world-frame plan parses as PlanResponse")
    check(math.hypot(w.path[0].x - sx, w.path[0].y - sy) < 1e-9 and math.hypot(w.path[-1].x - gx, w.path[-1].y - gy) < 1e-9,
          "the world-frame path runs from the world start to the world goal")
    check(abs(w.path[-1].t - w.metrics.length_m / 2.0) < 1e-9, "speed_mps 2.0 sets the times")
    e2 = evaluate.sync(client=client, body=EvaluateRequest(
        frame=frame, start=Start(x=sx, y=sy), goal=Goal(x=gx, y=gy),
        obstacle=Obstacle(x=ox, y=oy, radius=obstacle.radius, danger=obstacle.danger),
        path=[Point(x=p.x, y=p.y, t=p.t) for p in w.path]))
    check(isinstance(e2, EvaluateResponse) and abs(e2.metrics.length_m - w.metrics.length_m) < 1e-6,
          "a world-frame path posted back with its t evaluates")

    p = list_personalities.sync(client=client)
    check(isinstance(p, PersonalitiesResponse) and {x.name for x in p.presets} >= {"default", "cautious"}, "personalities lists the presets")
    speeds = {x.name: x.speed_mps for x in p.presets}
    check(speeds["default"] == 1.34 and speeds["hurried"] > 1.34 > speeds["cautious"], f"presets carry speed_mps {speeds}")
    m = list_models.sync(client=client)
    check(isinstance(m, ModelsResponse) and len(m.models) >= 1, f"models lists {len(m.models)} model(s)")

    bad = plan.sync_detailed(client=client, body=PlanRequest(start=Start(x=-1.0), goal=Goal(x=-2.0), obstacle=Obstacle(x=0.0, y=0.0, radius=3.0, danger=0.5)))
    check(bad.status_code == 422 and isinstance(bad.parsed, Problem), "an out-of-range radius is a 422 parsed as Problem")
    check(any(err.pointer == "/obstacle/radius" for err in bad.parsed.errors), "the Problem names /obstacle/radius")
    bad = plan.sync_detailed(client=client, body=PlanRequest(frame=Frame(origin=WorldPoint(x=0.0, y=0.0), heading_deg=400.0), start=Start(x=-1.0, y=0.0), goal=Goal(x=-2.0, y=1.0)))
    check(bad.status_code == 422 and any(err.pointer == "/frame/heading_deg" for err in bad.parsed.errors), "a heading of 400° is a 422 naming /frame/heading_deg")

    several_obstacles(client, personality)
    print("SDK round trip passed")


def pointers_of(response):
    return [err.pointer for err in response.parsed.errors] if isinstance(response.parsed, Problem) else []


def several_obstacles(client, personality):
    """Three obstacles through the generated client: plan (both planners, with
    the SFM), batch and evaluate keep them in the request's order in
    `metrics.obstacle_clearances_m`; bad lists are 422s naming the field."""
    # Listed out of their order along the corridor; the path of the straight
    # line x = -1 runs through the middle one only.
    three = [
        Obstacle(x=3.5, y=-6.0, radius=0.8, danger=0.4),
        Obstacle(x=-1.0, y=0.0, radius=1.0, danger=0.9),
        Obstacle(x=-3.0, y=5.0, radius=1.5, danger=0.6),
    ]

    def request(obstacles, planner=PlannerKind.POLICY, sfm=False):
        return PlanRequest(
            start=Start(x=-1.0), goal=Goal(x=-0.5),
            obstacles=obstacles, personality=personality, planner=planner, sfm=sfm,
        )

    for planner in (PlannerKind.POLICY, PlannerKind.OPTIMIZER):
        r = plan.sync(client=client, body=request(three, planner, True))
        check(isinstance(r, PlanResponse), f"plan with 3 obstacles ({planner.value}) parses as PlanResponse")
        c = r.metrics.obstacle_clearances_m
        check(isinstance(c, list) and len(c) == 3, f"{planner.value}: one clearance per obstacle ({c})")
        check(r.metrics.min_clearance_m == min(c), f"{planner.value}: min_clearance_m is the smallest of them")
        check(len(r.sfm.metrics.obstacle_clearances_m) == 3, f"{planner.value}: the SFM's metrics list 3 clearances too")
        # The same path scored obstacle by obstacle, in the one-element form:
        # each clearance is that obstacle's own, so the order is the request's.
        alone = []
        for o in three:
            e = evaluate.sync(client=client, body=EvaluateRequest(
                start=Start(x=-1.0), goal=Goal(x=-0.5),
                obstacle=o, personality=personality, path=[Point(x=p.x, y=p.y) for p in r.path]))
            alone.append(e.metrics.obstacle_clearances_m[0])
        check(alone == c, f"{planner.value}: clearances in the request's order")
        if planner == PlannerKind.OPTIMIZER:
            optimum = r

    path = [Point(x=-1.0, y=-12.0)] + [Point(x=-1.0, y=-10.0 + 2.0 * k) for k in range(10)] + [Point(x=-0.5, y=10.0)]
    e = evaluate.sync(client=client, body=EvaluateRequest(
        start=Start(x=-1.0), goal=Goal(x=-0.5),
        obstacles=three, personality=personality, path=path))
    check(isinstance(e, EvaluateResponse), "evaluate with 3 obstacles parses as EvaluateResponse")
    c = e.metrics.obstacle_clearances_m
    check(len(c) == 3 and c[1] < 0.0 < c[0] and c[2] > 0.0, f"evaluate: only the second obstacle is entered ({c})")
    check(abs(c[1] + 1.0) < 1e-9, "evaluate: a path through the centre has clearance -radius")
    rev = evaluate.sync(client=client, body=EvaluateRequest(
        start=Start(x=-1.0), goal=Goal(x=-0.5),
        obstacles=list(reversed(three)), personality=personality, path=path))
    check(rev.metrics.obstacle_clearances_m == list(reversed(c)), "evaluate: a reversed list reverses the clearances")
    opt = evaluate.sync(client=client, body=EvaluateRequest(
        start=Start(x=-1.0), goal=Goal(x=-0.5),
        obstacles=three, personality=personality, path=[Point(x=p.x, y=p.y) for p in optimum.path]))
    check(abs(opt.reward.total - optimum.reward.total) < 1e-9, "evaluating the optimiser's 3-obstacle path gives its reward")

    b = plan_batch.sync(client=client, body=BatchRequest(queries=[
        request(three), request(three[:1]), request([]), request(list(reversed(three)), PlannerKind.OPTIMIZER)]))
    check(isinstance(b, BatchResponse) and [len(x.metrics.obstacle_clearances_m) for x in b.results] == [3, 1, 0, 3],
          "batch: each result lists its own query's obstacles")
    check(b.results[2].metrics.min_clearance_m is None, "batch: no obstacles, min_clearance_m is null")

    # Bad input in either form, and both forms at once.
    both = plan.sync_detailed(client=client, body=PlanRequest(
        start=Start(x=-1.0), goal=Goal(x=-0.5), obstacle=three[0], obstacles=three[1:]))
    check(both.status_code == 422 and "/obstacle" in pointers_of(both), "obstacle and obstacles at once: a 422 naming /obstacle")
    bad_entry = [three[0], Obstacle(x=0.0, y=0.0, radius=3.0, danger=0.5), three[2]]
    for name, body in (
        ("plan", request(bad_entry)),
        ("batch", BatchRequest(queries=[request(three), request(bad_entry)])),
    ):
        fn = plan if name == "plan" else plan_batch
        bad = fn.sync_detailed(client=client, body=body)
        want = "/obstacles/1/radius" if name == "plan" else "/queries/1/obstacles/1/radius"
        check(bad.status_code == 422 and want in pointers_of(bad), f"{name}: a bad entry is a 422 naming {want}")
    seventeen = plan.sync_detailed(client=client, body=request([Obstacle(x=4.0, y=-10.0 + i, radius=0.5, danger=0.3) for i in range(17)], PlannerKind.OPTIMIZER))
    check(seventeen.status_code == 422 and pointers_of(seventeen) == ["/obstacles"], "17 obstacles: a 422 naming /obstacles")
    inside = evaluate.sync_detailed(client=client, body=EvaluateRequest(
        start=Start(x=-1.0), goal=Goal(x=-0.5),
        obstacles=[three[0], three[1], Obstacle(x=-1.0, y=-11.5, radius=1.0, danger=0.5)], path=path))
    msg = [err.message for err in inside.parsed.errors if err.pointer == "/start"] if isinstance(inside.parsed, Problem) else []
    check(inside.status_code == 422 and msg and "/obstacles/2" in msg[0], "a start inside the third obstacle: /start, naming /obstacles/2")
    moving_obstacles(client)


def moving_obstacles(client):
    """A cyclist crossing at 4 m/s, timed to meet a walker leaving at clock 30 s at y = 0."""
    meet = 30.0 + 12.0 / 1.34
    cyclist = Obstacle(x=-1.5 + 4.0 * meet, y=0.0, radius=1.0, danger=0.9, velocity=Velocity(x=-4.0, y=0.0))
    body = PlanRequest(start=Start(x=-1.0), goal=Goal(x=-2.0), obstacle=cyclist, depart_s=30.0,
                       planner=PlannerKind.OPTIMIZER)
    r = plan.sync(client=client, body=body)
    check(isinstance(r, PlanResponse) and r.path[0].t == 30.0, "a moving obstacle and depart_s: times are clock times from 30 s")
    check(r.metrics.min_clearance_m >= 0.0, f"the optimiser passes the cyclist in space and time ({r.metrics.min_clearance_m:.3g} m)")
    body.planner = PlannerKind.POLICY
    refused = plan.sync_detailed(client=client, body=body)
    models = list_models.sync(client=client)
    if not models.models[0].card.moving_obstacles:
        check(refused.status_code == 422 and pointers_of(refused) == ["/obstacle/velocity"],
              "a policy model that does not read motion: a 422 naming /obstacle/velocity")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)
