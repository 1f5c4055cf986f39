"""The README's Python snippet: plan one walker, then a batch in a world frame, with the
client generated from openapi/openapi.json (openapi-python-client). Usage:
python_client.py BASE_URL [API_KEY]; `make sdk-test` runs it against a live server."""

import sys

from pedplan_client import AuthenticatedClient, Client
from pedplan_client.api.planning import plan, plan_batch
from pedplan_client.models import (
    BatchRequest,
    Frame,
    Goal,
    Obstacle,
    Personality,
    PlannerKind,
    PlanRequest,
    Problem,
    Start,
    WorldPoint,
)

base_url = sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8080"
key = sys.argv[2] if len(sys.argv) > 2 else None
client = AuthenticatedClient(base_url=base_url, token=key) if key else Client(base_url=base_url)

# One walker in the corridor frame: x across the corridor, the start line at y = -12.
answer = plan.sync(client=client, body=PlanRequest(
    start=Start(x=-1.0),
    goal=Goal(x=-2.0),
    obstacles=[Obstacle(x=-1.2, y=0.0, radius=1.0, danger=0.8)],
    personality=Personality(preset="cautious"),
    planner=PlannerKind.OPTIMIZER,
))
if isinstance(answer, Problem):  # every error is a Problem (RFC 9457), fields under .errors
    raise SystemExit(f"{answer.title}: {answer.detail}")
print(f"reward {answer.reward.total:.4f}, clearance {answer.metrics.min_clearance_m:.2f} m, "
      f"arrives after {answer.path[-1].t:.1f} s")

# A batch in a world frame: the corridor's start line centred at (100, 50), walking at 30°
# from the world's +x; every point in and out is a world point.
frame = Frame(origin=WorldPoint(x=100.0, y=50.0), heading_deg=30.0)
walkers = [
    PlanRequest(frame=frame, start=Start(x=sx, y=sy), goal=Goal(x=119.0526, y=61.0),
                obstacles=[Obstacle(x=110.39, y=56.0, radius=1.0, danger=0.8)])
    for sx, sy in [(100.0, 50.0), (100.5, 49.134)]
]
batch = plan_batch.sync(client=client, body=BatchRequest(queries=walkers))
if isinstance(batch, Problem):
    raise SystemExit(f"{batch.title}: {batch.detail}")
for i, r in enumerate(batch.results):
    print(f"walker {i}: " + " ".join(f"({p.x:.2f}, {p.y:.2f})" for p in r.path))
