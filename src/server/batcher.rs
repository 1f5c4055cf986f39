//! Opportunistic micro-batching of lone policy plans (`POST /v1/plan`).
//!
//! One ONNX Runtime call costs about 6 µs of fixed overhead and 0.35 µs per
//! row, so under load most of a single plan's inference time is overhead.
//! Handlers hand lone policy queries (without the SFM) to one batching thread;
//! it takes every query waiting at that moment (up to [`MAX_BATCH`]), plans
//! them with one batched inference per model ([`plan_batch`]) and answers
//! each handler. Nothing ever waits for a batch to fill: a query that finds
//! the thread idle is planned alone at once, so light load pays only the
//! thread hop, and heavy load forms batches by itself.
//!
//! The queue is bounded ([`MAX_QUEUED`] jobs; past it a handler answers 503
//! overloaded at once) and a job whose handler has gone (timeout, client
//! disconnect) is dropped unplanned when its batch is taken.
//!
//! Results are exactly those of [`plan_one`]: a batch whose planning fails
//! as a whole (for example a personality outside a model's ranges) is
//! replanned query by query, so each query gets its own answer or error.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use tokio::sync::{mpsc, oneshot};

use super::metrics;
use crate::api::{PlanQuery, PlanResponse};
use crate::plan::{PARALLEL_POLICY_ANSWERS, PlanError, PolicyPlanner, plan_batch, plan_one};
use crate::policy::answer::PARALLEL_SCORING_QUERIES;

/// Most queries planned together: fewer than the policy runtime's and
/// `plan_batch`'s thresholds for spreading work over rayon's pool, so that
/// the batching thread stays one thread. A batch this large forms when the
/// thread was kept off a core while plans queued; waking the pool's threads
/// then would only take the cores from the handlers (rayon's idle threads
/// spin in `sched_yield` before they sleep again).
pub const MAX_BATCH: usize = {
    let pool = if PARALLEL_SCORING_QUERIES < PARALLEL_POLICY_ANSWERS {
        PARALLEL_SCORING_QUERIES
    } else {
        PARALLEL_POLICY_ANSWERS
    };
    pool - 1
};

/// Most jobs waiting for the batching thread: 16 full batches, about 2 ms of
/// inference.
pub const MAX_QUEUED: usize = 16 * MAX_BATCH;

type Reply = oneshot::Sender<Result<PlanResponse, PlanError>>;

struct Job {
    query: PlanQuery,
    reply: Reply,
}

/// The handle of the batching thread; the thread ends when the last handle is dropped.
pub struct PolicyBatcher {
    jobs: mpsc::Sender<Job>,
}

/// Why a batched plan got no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BatcherError {
    /// The queue is full: the server is overloaded.
    Full,
    /// The batching thread is gone (a fault).
    Gone,
}

impl PolicyBatcher {
    /// Starts the batching thread for `planner`.
    pub fn start(planner: Arc<dyn PolicyPlanner>) -> std::io::Result<Self> {
        let (jobs, mut queue) = mpsc::channel::<Job>(MAX_QUEUED);
        std::thread::Builder::new()
            .name("pedplan-batcher".into())
            .spawn(move || {
                let mut batch = Vec::with_capacity(MAX_BATCH);
                while let Some(first) = queue.blocking_recv() {
                    take_batch(first, &mut queue, &mut batch);
                    if batch.is_empty() {
                        continue;
                    }
                    // A panic drops this batch's reply senders (their handlers
                    // answer 500) and the thread goes on with the next batch.
                    let _ = catch_unwind(AssertUnwindSafe(|| answer(planner.as_ref(), &mut batch)));
                    batch.clear();
                }
            })?;
        Ok(PolicyBatcher { jobs })
    }

    /// Plans `query` (a policy query) in the next batch.
    pub async fn plan(
        &self,
        query: PlanQuery,
    ) -> Result<Result<PlanResponse, PlanError>, BatcherError> {
        let (reply, answer) = oneshot::channel();
        self.jobs
            .try_send(Job { query, reply })
            .map_err(|e| match e {
                mpsc::error::TrySendError::Full(_) => BatcherError::Full,
                mpsc::error::TrySendError::Closed(_) => BatcherError::Gone,
            })?;
        answer.await.map_err(|_| BatcherError::Gone)
    }
}

/// `first` and every job waiting behind it (up to [`MAX_BATCH`]), less those
/// whose handler has gone: nobody waits for their answers any more.
fn take_batch(first: Job, queue: &mut mpsc::Receiver<Job>, batch: &mut Vec<Job>) {
    batch.push(first);
    while batch.len() < MAX_BATCH {
        match queue.try_recv() {
            Ok(job) => batch.push(job),
            Err(_) => break,
        }
    }
    batch.retain(|job| !job.reply.is_closed());
}

/// Plans `batch` and answers each of its handlers; every query planned is
/// counted in `pedplan_planned_queries_total` before its answer is sent.
fn answer(planner: &dyn PolicyPlanner, batch: &mut Vec<Job>) {
    metrics::record_policy_batch(batch.len());
    let (queries, replies): (Vec<PlanQuery>, Vec<Reply>) =
        batch.drain(..).map(|j| (j.query, j.reply)).unzip();
    match plan_batch(&queries, Some(planner), false) {
        Ok(results) => {
            for result in &results {
                metrics::record_planned(result.planner);
            }
            for (reply, result) in replies.into_iter().zip(results) {
                let _ = reply.send(Ok(result));
            }
        }
        // A lone query's error is its own answer (`plan_one` is `plan_batch` of one).
        Err(e) if queries.len() == 1 => {
            for reply in replies {
                let _ = reply.send(Err(e.clone()));
            }
        }
        Err(_) => {
            for (query, reply) in queries.iter().zip(replies) {
                let result = plan_one(query, Some(planner));
                if let Ok(planned) = &result {
                    metrics::record_planned(planned.planner);
                }
                let _ = reply.send(result);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::ModelRef;
    use crate::error::ValidationError;
    use crate::path::{FREE_NODES, straight_free_nodes};
    use crate::personality::Personality;
    use crate::plan::PolicyError;
    use crate::scene::Scene;

    /// Plans the straight line; refuses an obstacle weight above 1.
    struct Straight;

    impl PolicyPlanner for Straight {
        fn check(
            &self,
            _: Option<&str>,
            _: &Scene,
            p: &Personality,
        ) -> Result<ModelRef, PolicyError> {
            if p.weights.obstacle > 1.0 {
                return Err(PolicyError::OutOfRange(ValidationError::single(
                    "/personality/weights/obstacle",
                    "too large",
                )));
            }
            Ok(ModelRef {
                id: "straight".into(),
                sha256: "0".into(),
            })
        }

        fn plan(
            &self,
            model: Option<&str>,
            queries: &[(Scene, Personality)],
        ) -> Result<(ModelRef, Vec<[f64; FREE_NODES]>), PolicyError> {
            let r = self.check(model, &queries[0].0, &Personality::default())?;
            Ok((
                r,
                queries
                    .iter()
                    .map(|(s, _)| straight_free_nodes(s))
                    .collect(),
            ))
        }
    }

    fn query(x: f64, obstacle_weight: f64) -> PlanQuery {
        let mut personality = Personality::default();
        personality.weights.obstacle = obstacle_weight;
        PlanQuery::policy(Scene::new(x, -x, &[]).unwrap(), personality)
    }

    #[test]
    fn a_batch_with_a_bad_query_answers_every_query_as_plan_one_would() {
        let queries = [query(-1.0, 0.1), query(2.0, 5.0), query(3.0, 0.1)];
        let mut batch = Vec::new();
        let mut answers = Vec::new();
        for q in &queries {
            let (reply, answer) = oneshot::channel();
            batch.push(Job {
                query: q.clone(),
                reply,
            });
            answers.push(answer);
        }
        answer(&Straight, &mut batch);
        assert!(batch.is_empty());
        for (q, mut a) in queries.iter().zip(answers) {
            assert_eq!(a.try_recv().unwrap(), plan_one(q, Some(&Straight)));
        }
    }

    #[test]
    fn jobs_whose_handler_has_gone_are_not_planned() {
        let (jobs, mut queue) = mpsc::channel::<Job>(8);
        let mut waiting = Vec::new();
        for i in 0..4 {
            let (reply, answer) = oneshot::channel();
            jobs.try_send(Job {
                query: query(-1.0 + i as f64, 0.1),
                reply,
            })
            .unwrap();
            waiting.push(answer);
        }
        // The handlers of jobs 1 and 2 time out.
        drop(waiting.remove(2));
        drop(waiting.remove(1));
        let first = queue.try_recv().unwrap();
        let mut batch = Vec::new();
        take_batch(first, &mut queue, &mut batch);
        let xs: Vec<f64> = batch.iter().map(|j| j.query.scene.start().x).collect();
        assert_eq!(xs, [-1.0, 2.0]);
    }

    #[test]
    fn a_full_queue_is_refused_at_once() {
        let batcher = PolicyBatcher {
            jobs: mpsc::channel::<Job>(1).0,
        };
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        // The receiver is gone: the thread has stopped.
        assert_eq!(
            rt.block_on(batcher.plan(query(0.0, 0.1))),
            Err(BatcherError::Gone)
        );
        let (jobs, _queue) = mpsc::channel::<Job>(1);
        let batcher = PolicyBatcher { jobs };
        let (reply, _answer) = oneshot::channel();
        batcher
            .jobs
            .try_send(Job {
                query: query(0.0, 0.1),
                reply,
            })
            .unwrap();
        assert_eq!(
            rt.block_on(batcher.plan(query(0.0, 0.1))),
            Err(BatcherError::Full)
        );
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn the_thread_answers_concurrent_queries_each_with_its_own_result() {
        let batcher = Arc::new(PolicyBatcher::start(Arc::new(Straight)).unwrap());
        let queries: Vec<PlanQuery> = (0..40)
            .map(|i| query(-4.0 + 0.2 * i as f64, if i % 7 == 3 { 5.0 } else { 0.1 }))
            .collect();
        let tasks: Vec<_> = queries
            .iter()
            .map(|q| {
                let (b, q) = (batcher.clone(), q.clone());
                tokio::spawn(async move { b.plan(q).await })
            })
            .collect();
        for (q, t) in queries.iter().zip(tasks) {
            assert_eq!(t.await.unwrap().unwrap(), plan_one(q, Some(&Straight)));
        }
    }
}
