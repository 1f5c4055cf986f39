//! Admission control by cost (docs/model.md §11.6): work is admitted or refused at once,
//! never queued without bound.
//!
//! Every planning request is weighed in *cost units* before any planning
//! starts and takes that many permits of one weighted [`Semaphore`] (tokio's,
//! a well-known part, not a scheduler of our own) for as long as its work
//! runs — on the worker threads, not in the handler, so a request that timed
//! out keeps its permits until its work has really stopped. A request whose
//! permits are not free gets a 503 `/problems/overloaded` with `Retry-After`
//! at once.
//!
//! One unit is one policy query: its inference, scoring and its ~1.2 kB of
//! JSON. The other weights are set against it from the time each takes on
//! one thread, `RAYON_NUM_THREADS=1 cargo run --release --example costs`
//! (two runs on the project's 2-core VM while it ran at a load average of
//! about 15, so the spread is wide; see docs/benchmarks.md, "Under load"):
//!
//! | work (with its JSON)                   | measured per query | ratio to a policy query | weight |
//! |----------------------------------------|--------------------|-------------------------|--------|
//! | policy query in a batch of 2 000       | 8.4–27.3 µs        | 1                       | [`POLICY_COST`] = 1 |
//! | optimiser query (default settings)     | 37.8–40.3 ms       | 1 500–4 500             | [`OPTIMIZER_COST`] = 1000 |
//! | optimiser query with a moving obstacle | 115 ms (four moving; 20 ms for four still) | about 5 optimiser queries | [`MOVING_OPTIMIZER_COST`] = 5000 |
//! | policy query with a moving obstacle, bundled model (four moving; three later runs on a quiet VM) | 465–478 µs (11–17 µs with four still) | 55–85 | [`MOVING_POLICY_COST`] = 64 |
//! | policy query with more counting obstacles than the network's 4 slots, bundled model (planned through its windows, docs/model.md §7.1, "More obstacles than slots"; two runs, 1 000 queries each) | 6 still 85–120 µs, 8 still 165–228 µs; 6 moving 2.0–2.3 ms, 8 moving 3.4–4.1 ms (4 still 14–19 µs) | 6, 12; 122–141, 215–235 | ([`WINDOWS_STILL_COST`] or [`MOVING_POLICY_COST`]) × (windows + 1): 8, 12; 256, 384 (on the safe side) |
//! | the SFM beside a query                 | 60–73 µs           | 2.7–7.2                 | [`SFM_COST`] = 8 |
//! | the SFM's trajectory in the answer (23.7 kB) | 59–93 µs     | 3.4–7.1                 | [`TRAJECTORY_COST`] = 8 |
//!
//! The optimiser weight stays at docs/model.md §11.6's "about a thousand": the measured
//! ratio is of that order, and a larger weight would only shrink how many
//! optimiser queries the capacity (fixed by the limits) admits beside policy
//! work, not change which requests fit on an idle server.
//!
//! The capacity is the cost of the largest batch the limits allow (every
//! query with the SFM and its trajectory, as many optimiser queries as the
//! optimiser limit allows), so any valid batch can be admitted on an idle
//! server — a batch that never could is refused by the limits with a 422,
//! not with an eternal 503.

use std::sync::Arc;

use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use super::problem::ApiError;
use crate::api::{PlanQuery, PlannerKind};

/// Cost units of one policy query.
pub const POLICY_COST: u64 = 1;
/// Cost units of one optimiser query (measured: about 1000 policy queries).
pub const OPTIMIZER_COST: u64 = 1000;
/// Cost units of one optimiser query with a moving obstacle that counts:
/// its search runs about five times (`cargo bench --bench core -- optimizer`:
/// 115 ms with four moving obstacles against 20 ms with four still ones).
pub const MOVING_OPTIMIZER_COST: u64 = 5 * OPTIMIZER_COST;
/// Cost units of one policy query with a moving obstacle that counts: its
/// candidates are pushed out in space and time, it gets a second look and
/// the polish, and an answer that still collides the escape (docs/model.md
/// §7.1). Measured with the bundled model and four moving obstacles timed
/// to meet the walker: 465–478 µs on one thread, 55–85 units (the `costs`
/// example, three runs).
pub const MOVING_POLICY_COST: u64 = 64;
/// Cost units of each window, and of the fusion of a policy query planned
/// through windows (docs/model.md §7.1, "More obstacles than slots") where
/// nothing that counts moves: the fusion repairs, polishes and escapes against every obstacle, which a
/// query within the slots does not (measured with the bundled model: six
/// still obstacles 6 units, eight 12; the `costs` example).
pub const WINDOWS_STILL_COST: u64 = 2;

/// What the policy's work on a query costs: one unit, or
/// [`MOVING_POLICY_COST`] where a counting obstacle moves; a query with
/// `counting` obstacles past the network's slots is planned through
/// `counting − 3` windows and their fusion, each about a query with a
/// moving obstacle where one moves, else [`WINDOWS_STILL_COST`].
fn policy_cost(moving: bool, counting: usize) -> u64 {
    use crate::policy::observation::OBS_SLOTS;
    let unit = if moving {
        MOVING_POLICY_COST
    } else {
        POLICY_COST
    };
    if counting <= OBS_SLOTS {
        return unit;
    }
    let windows = (counting - OBS_SLOTS + 1) as u64;
    (windows + 1) * unit.max(WINDOWS_STILL_COST)
}

/// Extra cost units of the SFM beside a query.
pub const SFM_COST: u64 = 8;
/// Extra cost units of the SFM's trajectory in the answer.
pub const TRAJECTORY_COST: u64 = 8;

/// Seconds a refused client is told to wait (`Retry-After`): the longest
/// request the capacity admits runs for about a second.
pub const RETRY_AFTER_S: u64 = 1;

/// What `query` costs, in units of one policy query.
pub fn query_cost(q: &PlanQuery) -> u64 {
    let w = q.personality.weights.obstacle;
    let (mut moving, mut counting) = (false, 0);
    for o in crate::reward::counting_obstacles(&q.scene, w) {
        moving |= o.is_moving();
        counting += 1;
    }
    let planner = match (q.planner, moving) {
        (PlannerKind::Policy, _) => policy_cost(moving, counting),
        (PlannerKind::Optimizer, false) => OPTIMIZER_COST,
        (PlannerKind::Optimizer, true) => MOVING_OPTIMIZER_COST,
    };
    let sfm = if q.sfm {
        SFM_COST + if q.sfm_trajectory { TRAJECTORY_COST } else { 0 }
    } else {
        0
    };
    planner + sfm
}

/// What parsing a batch body of `bytes` costs: a unit per KiB (a policy
/// query is about 120 bytes of request and takes about as long to plan as a
/// kilobyte takes to parse and validate).
pub fn parse_cost(bytes: usize) -> u64 {
    (bytes as u64).div_ceil(1024).max(1)
}

/// What all of `queries` cost.
pub fn batch_cost(queries: &[PlanQuery]) -> u64 {
    queries.iter().map(query_cost).sum()
}

/// The cost of the largest batch that `batch_limit` and `optimizer_limit`
/// allow. Its body is parsed (and weighed by [`parse_cost`]) before it is
/// planned, never at the same time, so the capacity need not hold both.
pub fn largest_batch_cost(batch_limit: usize, optimizer_limit: usize) -> u64 {
    let optimizer = optimizer_limit.min(batch_limit) as u64;
    let policy = batch_limit as u64 - optimizer;
    let sfm = SFM_COST + TRAJECTORY_COST;
    optimizer * (OPTIMIZER_COST + sfm) + policy * (POLICY_COST + sfm)
}

/// The server's capacity and the permits in use.
#[derive(Debug, Clone)]
pub struct Admission {
    permits: Arc<Semaphore>,
    capacity: u64,
}

/// Permits held while a request's work runs; dropping them gives them back.
#[derive(Debug)]
pub struct Admitted(#[allow(dead_code)] Option<OwnedSemaphorePermit>);

impl Admission {
    /// A capacity of `capacity` units (at most `u32::MAX`: tokio counts permits
    /// per acquisition in `u32`).
    pub fn new(capacity: u64) -> Self {
        let capacity = capacity.clamp(1, u32::MAX as u64);
        Admission {
            permits: Arc::new(Semaphore::new(capacity as usize)),
            capacity,
        }
    }

    /// The capacity for these limits: the largest batch they allow.
    pub fn for_limits(batch_limit: usize, optimizer_limit: usize) -> Self {
        Self::new(largest_batch_cost(batch_limit, optimizer_limit))
    }

    pub fn capacity(&self) -> u64 {
        self.capacity
    }

    /// Units in use now.
    pub fn in_use(&self) -> u64 {
        self.capacity - self.permits.available_permits() as u64
    }

    /// Takes `cost` units now, or refuses at once with 503 overloaded.
    pub fn try_admit(&self, cost: u64) -> Result<Admitted, ApiError> {
        let cost = cost.clamp(1, self.capacity) as u32;
        match self.permits.clone().try_acquire_many_owned(cost) {
            Ok(permit) => Ok(Admitted(Some(permit))),
            Err(_) => {
                super::metrics::record_refusal();
                Err(ApiError::Overloaded {
                    retry_after_s: RETRY_AFTER_S,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_batch_the_limits_allow_is_admitted_on_an_idle_server() {
        let admission = Admission::for_limits(10_000, 256);
        let whole = admission
            .try_admit(largest_batch_cost(10_000, 256))
            .unwrap();
        assert_eq!(admission.in_use(), admission.capacity());
        assert!(matches!(
            admission.try_admit(1),
            Err(ApiError::Overloaded { .. })
        ));
        drop(whole);
        assert_eq!(admission.in_use(), 0);
        assert!(admission.try_admit(1).is_ok());
    }

    #[test]
    fn a_query_with_a_moving_obstacle_weighs_its_heavier_work() {
        use crate::api::PlanRequest;
        let plan = |planner: &str, obstacle: serde_json::Value| {
            let r: PlanRequest = serde_json::from_value(serde_json::json!({
                "start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": planner, "obstacle": obstacle
            }))
            .unwrap();
            PlanQuery::try_from(&r).unwrap()
        };
        let still = serde_json::json!({"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8});
        let crossing = serde_json::json!({"x": 34.0, "y": 0.0, "radius": 1.0, "danger": 0.8,
                                          "velocity": {"x": -4.0, "y": 0.0}});
        let gone = serde_json::json!({"x": 5000.0, "y": 0.0, "radius": 1.0, "danger": 0.8,
                                      "velocity": {"x": -4.0, "y": 0.0}});
        for (planner, still_cost, moving_cost) in [
            ("optimizer", OPTIMIZER_COST, MOVING_OPTIMIZER_COST),
            ("policy", POLICY_COST, MOVING_POLICY_COST),
        ] {
            assert_eq!(query_cost(&plan(planner, still.clone())), still_cost);
            assert_eq!(query_cost(&plan(planner, crossing.clone())), moving_cost);
            // One that cannot reach the corridor in time costs what a still one does.
            assert_eq!(query_cost(&plan(planner, gone.clone())), still_cost);
        }
        assert_eq!(MOVING_OPTIMIZER_COST, 5 * OPTIMIZER_COST);
        assert_eq!(MOVING_POLICY_COST, 64 * POLICY_COST);
    }

    #[test]
    fn a_policy_query_past_the_slots_weighs_its_windows_and_their_fusion() {
        assert_eq!(policy_cost(false, 4), POLICY_COST);
        assert_eq!(policy_cost(true, 4), MOVING_POLICY_COST);
        // Five obstacles: two windows and the fusion.
        assert_eq!(policy_cost(false, 5), 3 * WINDOWS_STILL_COST);
        assert_eq!(policy_cost(true, 5), 3 * MOVING_POLICY_COST);
        assert_eq!(policy_cost(true, 8), 6 * MOVING_POLICY_COST);
    }

    #[test]
    fn an_optimiser_query_weighs_a_thousand_policy_queries() {
        assert_eq!(OPTIMIZER_COST / POLICY_COST, 1000);
        assert_eq!(
            largest_batch_cost(10_000, 256),
            256 * (1000 + 16) + 9744 * (1 + 16)
        );
    }
}
