"""SDK round trip: the Python client generated from openapi/openapi.json
(openapi-python-client) against a live server. Usage: sdk_roundtrip.py BASE_URL [API_KEY].
With API_KEY (a server started with --api-keys-file) every call goes through the
generated AuthenticatedClient, and a call without the key must be a 401 Problem.

Every call goes through the generated, typed functions and models; a response
that does not parse into its model fails here.
"""

import sys

from pedplan_client import AuthenticatedClient, Client
from pedplan_client.api.planning import evaluate_route, plan, plan_batch_route
from pedplan_client.api.reference import models, personalities
from pedplan_client.models import (
    BatchRequest,
    BatchResponse,
    EvaluateRequest,
    EvaluateRequestGoal,
    EvaluateRequestStart,
    Evaluation,
    ModelsResponse,
    ObstacleDto,
    PersonalitiesResponse,
    PersonalityDto,
    PlannerKind,
    PlanRequest,
    PlanRequestGoal,
    PlanRequestStart,
    PlanResponse,
    PointDto,
    Problem,
    WalkingSide,
    WeightsPatch,
)


def check(cond, what):
    if not cond:
        raise SystemExit(f"SDK round trip FAILED: {what}")
    print(f"ok  {what}")


def main(base_url: str, api_key: str | None = None) -> None:
    if api_key:
        client = AuthenticatedClient(base_url=base_url, token=api_key, raise_on_unexpected_status=True, timeout=60.0)
        anonymous = Client(base_url=base_url, raise_on_unexpected_status=True, timeout=60.0)
        denied = models.sync_detailed(client=anonymous)
        check(denied.status_code == 401 and isinstance(denied.parsed, Problem), "without the key: a 401 parsed as Problem")
        check(denied.parsed.type_ == "/problems/unauthorized", "the Problem is /problems/unauthorized")
        check(denied.headers.get("www-authenticate", "").startswith("Bearer"), "WWW-Authenticate starts with Bearer")
    else:
        client = Client(base_url=base_url, raise_on_unexpected_status=True, timeout=60.0)
    obstacle = ObstacleDto(x=-1.2, y=0.0, radius=1.0, danger=0.8)
    personality = PersonalityDto(
        preset="default", weights=WeightsPatch(obstacle=0.2), bias=40.0, walking_side=WalkingSide.LEFT
    )

    def plan_request(planner, sfm):
        return PlanRequest(
            start=PlanRequestStart(x=-1.0, y=-12.0),
            goal=PlanRequestGoal(x=-2.0),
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

    b = plan_batch_route.sync(
        client=client,
        body=BatchRequest(queries=[plan_request(PlannerKind.POLICY, False), plan_request(PlannerKind.OPTIMIZER, False)] * 3),
    )
    check(isinstance(b, BatchResponse) and len(b.results) == 6, "batch of 6 parses as BatchResponse, in order")
    check([x.planner for x in b.results] == [PlannerKind.POLICY, PlannerKind.OPTIMIZER] * 3, "batch keeps the order of the queries")

    e = evaluate_route.sync(
        client=client,
        body=EvaluateRequest(
            start=EvaluateRequestStart(x=-1.0),
            goal=EvaluateRequestGoal(x=-2.0),
            obstacle=obstacle,
            personality=personality,
            path=[PointDto(x=p.x, y=p.y) for p in optimum.path],
        ),
    )
    check(isinstance(e, Evaluation), "evaluate parses as Evaluation")
    check(abs(e.reward.total - optimum.reward.total) < 1e-9, "evaluating the optimiser's path gives its reward")

    p = personalities.sync(client=client)
    check(isinstance(p, PersonalitiesResponse) and {x.name for x in p.presets} >= {"default", "cautious"}, "personalities lists the presets")
    m = models.sync(client=client)
    check(isinstance(m, ModelsResponse) and len(m.models) >= 1, f"models lists {len(m.models)} model(s)")

    bad = plan.sync_detailed(client=client, body=PlanRequest(start=PlanRequestStart(x=-1.0), goal=PlanRequestGoal(x=-2.0), obstacle=ObstacleDto(x=0.0, y=0.0, radius=3.0, danger=0.5)))
    check(bad.status_code == 422 and isinstance(bad.parsed, Problem), "an out-of-range radius is a 422 parsed as Problem")
    check(any(err.pointer == "/obstacle/radius" for err in bad.parsed.errors), "the Problem names /obstacle/radius")
    print("SDK round trip passed")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)
