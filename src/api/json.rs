//! The JSON of a plan's answer ([`PlanResponse`]), written straight into a
//! byte buffer: byte for byte what `serde_json::to_writer` writes from the
//! types' derived `Serialize`, about twice as fast.
//!
//! A plan's answer is mostly numbers under a few fixed keys (a 12-point
//! path, six reward components, the metrics; with the SFM a trajectory of
//! up to 1 200 points). serde_json formats each number with the same
//! formatter used here, but also scans every key for characters to escape
//! and steps through its map state machine for every field, which costs as
//! much again as the numbers. Here the keys are written as the literals they
//! are; numbers go through serde_json's own [`CompactFormatter`] (so `-0.0`,
//! exponents and non-finite values, `null`, come out exactly as serde_json
//! writes them), strings through serde_json itself (escaping). The derived
//! `Serialize` stays the reference: the tests compare the two on arbitrary
//! answers, every optional part present and absent.

use serde_json::ser::{CompactFormatter, Formatter};

use super::{ModelRef, PlanResponse, PlannerKind, SfmResultDto, TimedPoint};
use crate::reward::{Metrics, Reward};

/// Appends the JSON of `response` to `out`.
pub fn write_plan_response(out: &mut Vec<u8>, response: &PlanResponse) {
    out.extend_from_slice(match response.planner {
        PlannerKind::Policy => br#"{"planner":"policy""#,
        PlannerKind::Optimizer => br#"{"planner":"optimizer""#,
    });
    if let Some(model) = &response.model {
        out.extend_from_slice(br#","model":"#);
        write_model(out, model);
    }
    out.push(b',');
    write_scored_path(out, &response.path, &response.reward, &response.metrics);
    if let Some(sfm) = &response.sfm {
        out.extend_from_slice(br#","sfm":"#);
        write_sfm(out, sfm);
    }
    out.push(b'}');
}

/// Room for one plan's answer without the SFM (the bundled model's answers
/// are about 1.4 kB): what buffers of answers are sized by.
pub const PLAN_JSON_BYTES: usize = 1536;

/// `response`'s JSON in a buffer of its own, allocated once at about its size.
pub fn plan_response_json(response: &PlanResponse) -> Vec<u8> {
    let sfm = response
        .sfm
        .as_ref()
        .map_or(0, |s| PLAN_JSON_BYTES + 72 * s.trajectory.len());
    let mut out = Vec::with_capacity(PLAN_JSON_BYTES + sfm);
    write_plan_response(&mut out, response);
    out
}

fn write_model(out: &mut Vec<u8>, model: &ModelRef) {
    out.extend_from_slice(br#"{"id":"#);
    write_str(out, &model.id);
    out.extend_from_slice(br#","sha256":"#);
    write_str(out, &model.sha256);
    out.push(b'}');
}

/// Appends the JSON of the SFM's part of an answer to `out`.
pub fn write_sfm(out: &mut Vec<u8>, sfm: &SfmResultDto) {
    out.push(b'{');
    if !sfm.trajectory.is_empty() {
        out.extend_from_slice(br#""trajectory":"#);
        write_points(out, &sfm.trajectory);
        out.push(b',');
    }
    write_scored_path(out, &sfm.path, &sfm.reward, &sfm.metrics);
    out.extend_from_slice(if sfm.reached_goal {
        br#","reached_goal":true}"#
    } else {
        br#","reached_goal":false}"#
    });
}

/// `"path":...,"reward":...,"metrics":...`, the members both a plan and
/// its SFM part have.
fn write_scored_path(out: &mut Vec<u8>, path: &[TimedPoint], reward: &Reward, metrics: &Metrics) {
    out.extend_from_slice(br#""path":"#);
    write_points(out, path);
    out.extend_from_slice(br#","reward":"#);
    write_reward(out, reward);
    out.extend_from_slice(br#","metrics":"#);
    write_metrics(out, metrics);
}

fn write_points(out: &mut Vec<u8>, points: &[TimedPoint]) {
    out.push(b'[');
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        number(out, br#"{"x":"#, p.x);
        number(out, br#","y":"#, p.y);
        number(out, br#","t":"#, p.t);
        out.push(b'}');
    }
    out.push(b']');
}

fn write_reward(out: &mut Vec<u8>, reward: &Reward) {
    number(out, br#"{"total":"#, reward.total);
    out.extend_from_slice(br#","components":"#);
    for (i, (key, c)) in reward.components.iter().enumerate() {
        // The keys are plain identifiers: no escaping needed.
        out.extend_from_slice(if i == 0 { b"{\"" } else { b",\"" });
        out.extend_from_slice(key.as_bytes());
        out.extend_from_slice(b"\":");
        number(out, br#"{"raw":"#, c.raw);
        number(out, br#","weight":"#, c.weight);
        number(out, br#","weighted":"#, c.weighted);
        out.push(b'}');
    }
    out.extend_from_slice(b"}}");
}

/// A number after its key: `head` is the key with the punctuation before
/// and after it (`{"x":`, `,"y":`), a key that needs no escaping.
#[inline(always)]
fn number(out: &mut Vec<u8>, head: &[u8], v: f64) {
    out.extend_from_slice(head);
    write_f64(out, v);
}

fn write_metrics(out: &mut Vec<u8>, m: &Metrics) {
    number(out, br#"{"length_m":"#, m.length_m);
    out.extend_from_slice(br#","min_clearance_m":"#);
    match m.min_clearance_m {
        Some(v) => write_f64(out, v),
        None => out.extend_from_slice(b"null"),
    }
    out.extend_from_slice(br#","obstacle_clearances_m":["#);
    for (i, &v) in m.obstacle_clearances_m.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        write_f64(out, v);
    }
    out.extend_from_slice(br#"],"direction_changes":"#);
    write_u32(out, m.direction_changes);
    out.extend_from_slice(br#","wrong_side_samples":"#);
    write_u32(out, m.wrong_side_samples);
    out.extend_from_slice(br#","boundary_samples":"#);
    write_u32(out, m.boundary_samples);
    out.push(b'}');
}

/// As serde_json writes an `f64`: non-finite values as `null`.
fn write_f64(out: &mut Vec<u8>, v: f64) {
    // Writing into a `Vec` cannot fail.
    let _ = if v.is_finite() {
        CompactFormatter.write_f64(out, v)
    } else {
        CompactFormatter.write_null(out)
    };
}

fn write_u32(out: &mut Vec<u8>, v: u32) {
    let _ = CompactFormatter.write_u32(out, v);
}

/// A string, escaped by serde_json.
fn write_str(out: &mut Vec<u8>, s: &str) {
    // A `str` always serialises, and writing into a `Vec` cannot fail.
    let _ = serde_json::to_writer(out, s);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reward::{Component, Components};
    use proptest::prelude::*;
    use std::sync::Arc;

    /// Any `f64`, the awkward ones often.
    fn number() -> impl Strategy<Value = f64> {
        prop_oneof![
            any::<f64>(),
            -30.0..30.0f64,
            Just(0.0),
            Just(-0.0),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(f64::MIN_POSITIVE / 8.0),
            Just(1e300),
            Just(f64::from(-1.644_244_8_f32)),
        ]
    }

    fn points(max: usize) -> impl Strategy<Value = Vec<TimedPoint>> {
        prop::collection::vec(
            (number(), number(), number()).prop_map(|(x, y, t)| TimedPoint { x, y, t }),
            0..max,
        )
    }

    fn component() -> impl Strategy<Value = Component> {
        (number(), number(), number()).prop_map(|(raw, weight, weighted)| Component {
            raw,
            weight,
            weighted,
        })
    }

    fn reward() -> impl Strategy<Value = Reward> {
        (number(), prop::collection::vec(component(), 6)).prop_map(|(total, c)| Reward {
            total,
            components: Components {
                shortest_path: c[0],
                direction_change: c[1],
                parallel: c[2],
                walking_side: c[3],
                boundary: c[4],
                obstacle: c[5],
            },
        })
    }

    fn metrics() -> impl Strategy<Value = Metrics> {
        (
            number(),
            prop::option::of(number()),
            prop::collection::vec(number(), 0..5),
            any::<u32>(),
            any::<u32>(),
            any::<u32>(),
        )
            .prop_map(|(length_m, min_clearance_m, clearances, a, b, c)| Metrics {
                length_m,
                min_clearance_m,
                obstacle_clearances_m: clearances,
                direction_changes: a,
                wrong_side_samples: b,
                boundary_samples: c,
            })
    }

    fn response() -> impl Strategy<Value = PlanResponse> {
        let sfm = (points(4), points(13), reward(), metrics(), any::<bool>()).prop_map(
            |(trajectory, path, reward, metrics, reached_goal)| SfmResultDto {
                trajectory,
                path,
                reward,
                metrics,
                reached_goal,
            },
        );
        // Model names with quotes, backslashes, control and non-ASCII characters.
        let model = ("\\PC{0,12}|[\"\\\\\u{0}-\u{1f}é€😀]{0,6}", "[0-9a-f]{0,64}").prop_map(
            |(id, sha256)| ModelRef {
                id: Arc::from(id.as_str()),
                sha256: Arc::from(sha256.as_str()),
            },
        );
        (
            prop_oneof![Just(PlannerKind::Policy), Just(PlannerKind::Optimizer)],
            prop::option::of(model),
            points(13),
            reward(),
            metrics(),
            prop::option::of(sfm),
        )
            .prop_map(
                |(planner, model, path, reward, metrics, sfm)| PlanResponse {
                    planner,
                    model,
                    path,
                    reward,
                    metrics,
                    sfm,
                },
            )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn the_same_bytes_as_serde_json(r in response()) {
            let want = serde_json::to_vec(&r).unwrap();
            let got = plan_response_json(&r);
            prop_assert_eq!(String::from_utf8(got).unwrap(), String::from_utf8(want).unwrap());
        }
    }

    #[test]
    fn an_answer_of_the_server_reads_back_as_itself() {
        let text = r#"{"planner":"policy","model":{"id":"default","sha256":"62c0"},"path":[{"x":-1.0,"y":-12.0,"t":0.0},{"x":-1.6442447900772095,"y":-10.0,"t":1.5680614612431962}],"reward":{"total":0.09635450575497209,"components":{"shortest_path":{"raw":-4.897995522850607,"weight":0.004,"weighted":-0.019591982091402428},"direction_change":{"raw":0.0,"weight":0.03,"weighted":0.0},"parallel":{"raw":-2.549351215362549,"weight":0.01,"weighted":-0.02549351215362549},"walking_side":{"raw":-0.0,"weight":0.002,"weighted":-0.0},"boundary":{"raw":-0.0,"weight":0.0005,"weighted":-0.0},"obstacle":{"raw":1.4144,"weight":0.1,"weighted":0.14144}}},"metrics":{"length_m":22.22121496306571,"min_clearance_m":0.5178773811429322,"obstacle_clearances_m":[0.5178773811429322],"direction_changes":0,"wrong_side_samples":0,"boundary_samples":0}}"#;
        let r: PlanResponse = serde_json::from_str(text).unwrap();
        assert_eq!(String::from_utf8(plan_response_json(&r)).unwrap(), text);
    }
}
