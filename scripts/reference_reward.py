#!/usr/bin/env python3
"""Independent reference for the reward of docs/model.md §3-§4 and the metrics of docs/model.md §11.

Written from docs/model.mdalone (plain Python + math), to check the Rust
implementation (`tests/reference_reward.rs` pipes cases through it).

Input (stdin): a JSON array of cases, each
    {"start_x": float, "goal_x": float,
     "obstacles": [{"x": float, "y": float, "radius": float, "danger": float,
                    "velocity": {"x": float, "y": float} (optional, m/s)}, ...],
     "depart_s": float (optional, 0), "speed_mps": float (optional, 1.34),
     "weights": {"shortest_path": float, "direction_change": float, "parallel": float,
                 "walking_side": float, "boundary": float, "obstacle": float},
     "bias": float, "walking_side": "left" | "right",
     "path": [[x, y], ... 12 points: S, P_1..P_10, G]}
Output (stdout): a JSON array, one object per case:
    {"raw": {six API keys: R_i}, "total": R,
     "metrics": {"length_m", "min_clearance_m" (null without obstacles),
                 "obstacle_clearances_m" (one per obstacle, in order),
                 "direction_changes", "wrong_side_samples", "boundary_samples"}}

Usage: python3 scripts/reference_reward.py < cases.json
"""

import json
import math
import sys

N = 220  # samples s_0..s_N
SAMPLES_PER_SEGMENT = 20
KEYS = ["shortest_path", "direction_change", "parallel", "walking_side", "boundary", "obstacle"]


def theta(n):
    """Heaviside step of docs/model.md §4: 1 if n >= 0 else 0."""
    return 1 if n >= 0 else 0


def unsigned_angle_deg(a, b):
    """Unsigned angle between vectors a and b, degrees in [0, 180]."""
    na = math.sqrt(a[0] * a[0] + a[1] * a[1])
    nb = math.sqrt(b[0] * b[0] + b[1] * b[1])
    c = (a[0] * b[0] + a[1] * b[1]) / (na * nb)
    c = max(-1.0, min(1.0, c))
    return math.degrees(math.acos(c))


def samples(points):
    """s_j for j = 0..N (docs/model.md §3), by index: s_j = P_i + t p_i, i = j // 20, t = (j % 20) / 20."""
    out = []
    for j in range(N):
        i = j // SAMPLES_PER_SEGMENT
        t = (j % SAMPLES_PER_SEGMENT) / SAMPLES_PER_SEGMENT
        (x0, y0), (x1, y1) = points[i], points[i + 1]
        out.append((x0 + (x1 - x0) * t, y0 + (y1 - y0) * t))
    out.append(tuple(points[11]))  # s_N = G
    return out


def sample_times(points, depart_s, speed_mps):
    """tau_j for j = 0..N (docs/model.md §13): tau0 + (C_i + f L_i) / v, and tau0 + C_11 / v for s_N."""
    lengths = [math.hypot(points[i + 1][0] - points[i][0], points[i + 1][1] - points[i][1]) for i in range(11)]
    before = [sum(lengths[:i]) for i in range(12)]
    out = []
    for j in range(N):
        i = j // SAMPLES_PER_SEGMENT
        f = (j % SAMPLES_PER_SEGMENT) / SAMPLES_PER_SEGMENT
        out.append(depart_s + (before[i] + f * lengths[i]) / speed_mps)
    out.append(depart_s + before[11] / speed_mps)
    return out


def score(case):
    pts = [tuple(p) for p in case["path"]]
    assert len(pts) == 12
    segs = [(pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]) for i in range(11)]
    s = samples(pts)
    side = case["walking_side"]
    obstacles = case.get("obstacles", [])

    r1 = -sum(p[0] * p[0] + p[1] * p[1] for p in segs) + case["bias"]
    r2 = -sum(theta(unsigned_angle_deg(segs[i], segs[i + 1]) - 30.0) for i in range(10))
    r3 = -sum(abs(s[j + 1][0] - s[j][0]) for j in range(N))
    if side == "left":
        r4 = -sum(theta(x) for x, _ in s)
    elif side == "right":
        r4 = -sum(theta(-x) for x, _ in s)
    else:
        raise ValueError("walking_side must be left or right")
    r5 = -sum(theta(abs(x) - 4.5) for x, _ in s)
    # R6 = sum over obstacles of the sum over samples (docs/model.md §4, §1.4).
    r6 = 0.0
    clearances = []
    times = sample_times(pts, case.get("depart_s", 0.0), case.get("speed_mps", 1.34))
    for obs in obstacles:
        x0, y0, r, d = obs["x"], obs["y"], obs["radius"], obs["danger"]
        w = obs.get("velocity", {"x": 0.0, "y": 0.0})
        r6_o = 0.0
        own = None
        for (x, y), tau in zip(s, times):
            # Where the obstacle is when the walker reaches this sample.
            ox, oy = x0 + tau * w["x"], y0 + tau * w["y"]
            delta = (x - ox) * (x - ox) + (y - oy) * (y - oy) - r * r
            if delta < 0:
                r6_o += delta / (r * r) * d * d
            elif delta > 0:
                r6_o += 0.01 * d * d
            clearance = math.hypot(x - ox, y - oy) - r
            own = clearance if own is None else min(own, clearance)
        r6 += r6_o
        clearances.append(own)
    min_clearance = min(clearances) if clearances else None

    raw = dict(zip(KEYS, [r1, float(r2), r3, float(r4), float(r5), r6]))
    w = case["weights"]
    total = sum(w[k] * raw[k] for k in KEYS)
    return {
        "raw": raw,
        "total": total,
        "metrics": {
            "length_m": sum(math.hypot(p[0], p[1]) for p in segs),
            "min_clearance_m": min_clearance,
            "obstacle_clearances_m": clearances,
            "direction_changes": -r2,
            "wrong_side_samples": -r4,
            "boundary_samples": -r5,
        },
    }


def main():
    cases = json.load(sys.stdin)
    json.dump([score(c) for c in cases], sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
