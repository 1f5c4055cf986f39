//! The JSON of docs/model.md §11: request and response types shared, unchanged, by the
//! CLI and the HTTP server, and their parsing into validated domain types.
//!
//! Parse, don't validate: a raw request (`*Request`) becomes a [`PlanQuery`] or
//! an [`EvaluateQuery`] through `TryFrom`, which collects *every* problem with a
//! JSON pointer and a message that says how to fix it. Unknown fields are
//! rejected, so nothing a user sent is silently ignored.

pub mod json;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::components::PerComponent;
use crate::error::ValidationError;
use crate::frame::{Frame, LINE_TOLERANCE_M};
use crate::path::{NODE_COUNT, Path, node_y};
use crate::personality::{Personality, Preset, WalkingSide, Weights, check_speed};
use crate::reward::{Metrics, Reward};
use crate::scene::{GOAL_Y_M, MAX_OBSTACLES, Obstacle, Point, START_Y_M, Scene};

/// Most queries one `/v1/plan/batch` request may carry by default.
pub const DEFAULT_BATCH_LIMIT: usize = 10_000;

/// Deserializers that accept only JSON objects where the API has objects.
///
/// serde's derived `Deserialize` of a struct also accepts a JSON array of its
/// fields in order (`"weights": [0.1, null]`, `"start": [1, -12]`), which the
/// API does not document and which would silently bind values by position.
/// These reject anything but an object with "expected a JSON object", while
/// keeping `serde_path_to_error`'s pointer into the fields.
pub(crate) mod object_only {
    use std::fmt;
    use std::marker::PhantomData;

    use serde::de::value::MapAccessDeserializer;
    use serde::de::{Deserialize, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};

    /// A `T` read from a JSON object only.
    pub struct Object<T>(pub PhantomData<T>);

    impl<'de, T: Deserialize<'de>> DeserializeSeed<'de> for Object<T> {
        type Value = T;
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<T, D::Error> {
            d.deserialize_any(self)
        }
    }

    impl<'de, T: Deserialize<'de>> Visitor<'de> for Object<T> {
        type Value = T;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a JSON object")
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            T::deserialize(MapAccessDeserializer::new(map))
        }
    }

    struct OptObject<T>(PhantomData<T>);

    impl<'de, T: Deserialize<'de>> Visitor<'de> for OptObject<T> {
        type Value = Option<T>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a JSON object or null")
        }
        fn visit_unit<E>(self) -> Result<Option<T>, E> {
            Ok(None)
        }
        fn visit_none<E>(self) -> Result<Option<T>, E> {
            Ok(None)
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Option<T>, A::Error> {
            T::deserialize(MapAccessDeserializer::new(map)).map(Some)
        }
    }

    struct Objects<T>(PhantomData<T>);

    impl<'de, T: Deserialize<'de>> Visitor<'de> for Objects<T> {
        type Value = Vec<T>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("an array of JSON objects")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
            let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1024));
            while let Some(v) = seq.next_element_seed(Object::<T>(PhantomData))? {
                out.push(v);
            }
            Ok(out)
        }
    }

    /// A required object field.
    pub fn object<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<T, D::Error> {
        d.deserialize_any(Object::<T>(PhantomData))
    }

    /// An optional object field (`null` or left out is `None`).
    pub fn opt_object<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        d: D,
    ) -> Result<Option<T>, D::Error> {
        d.deserialize_any(OptObject::<T>(PhantomData))
    }

    struct OptObjects<T>(PhantomData<T>);

    impl<'de, T: Deserialize<'de>> Visitor<'de> for OptObjects<T> {
        type Value = Option<Vec<T>>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("an array of JSON objects or null")
        }
        fn visit_unit<E>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_none<E>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
            Objects::<T>(PhantomData).visit_seq(seq).map(Some)
        }
    }

    /// An optional array of objects (`null` or left out is `None`).
    pub fn opt_objects<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        d: D,
    ) -> Result<Option<Vec<T>>, D::Error> {
        d.deserialize_any(OptObjects::<T>(PhantomData))
    }

    /// An array of objects.
    pub fn objects<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        d: D,
    ) -> Result<Vec<T>, D::Error> {
        d.deserialize_seq(Objects::<T>(PhantomData))
    }

    std::thread_local! {
        /// Most queries a batch read on this thread may hold (see [`super::with_batch_limit`]).
        pub(super) static BATCH_LIMIT: std::cell::Cell<usize> = const { std::cell::Cell::new(usize::MAX) };
    }

    struct LimitedObjects<T>(PhantomData<T>);

    impl<'de, T: Deserialize<'de>> Visitor<'de> for LimitedObjects<T> {
        type Value = Vec<T>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("an array of JSON objects")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
            let limit = BATCH_LIMIT.with(|l| l.get());
            let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1024));
            while out.len() < limit {
                match seq.next_element_seed(Object::<T>(PhantomData))? {
                    Some(v) => out.push(v),
                    None => return Ok(out),
                }
            }
            // One more item (skipped unread) is one too many.
            if seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
                return Err(serde::de::Error::custom(format!(
                    "holds more than {limit} queries; at most {limit} are allowed per batch: split it into several requests"
                )));
            }
            Ok(out)
        }
    }

    /// An array of objects of at most [`BATCH_LIMIT`] items, refused at the
    /// first item too many (so an oversized batch is never held whole).
    pub fn batch_objects<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
        d: D,
    ) -> Result<Vec<T>, D::Error> {
        d.deserialize_seq(LimitedObjects::<T>(PhantomData))
    }
}

/// Runs `parse` (e.g. `from_json_slice::<BatchRequest>`) with `limit` as the
/// most queries a batch may hold: the parser refuses the batch at the first
/// query beyond it, naming `/queries`, instead of building it whole first.
pub fn with_batch_limit<R>(limit: usize, parse: impl FnOnce() -> R) -> R {
    let before = object_only::BATCH_LIMIT.with(|l| l.replace(limit));
    let out = parse();
    object_only::BATCH_LIMIT.with(|l| l.set(before));
    out
}

/// A start or goal. In the corridor frame `y` may be left out (it is -12 for
/// the start, 10 for the goal); with a `frame` both coordinates are the world
/// point's and both are required.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EndPoint {
    /// Metres across the corridor, in `[-5, 5]` (or the world `x` with a frame).
    #[schema(example = -1.0)]
    pub x: f64,
    /// Must be -12 for the start and 10 for the goal when given (or the world `y` with a frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
}

/// A point of a path sent in, metres: corridor frame, or world with a `frame`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PointDto {
    #[schema(example = -1.0)]
    pub x: f64,
    #[schema(example = -12.0)]
    pub y: f64,
    /// Ignored: a plan's path can be posted back as it came (the answer
    /// computes its own times).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t: Option<f64>,
}

impl From<Point> for PointDto {
    fn from(p: Point) -> Self {
        PointDto {
            x: p.x,
            y: p.y,
            t: None,
        }
    }
}

/// A point of an answer with its time: in the query's frame (the corridor's,
/// or the world's with a `frame`), seconds since the start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TimedPoint {
    pub x: f64,
    pub y: f64,
    /// Seconds since the start.
    pub t: f64,
}

/// A world point, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct WorldPointDto {
    #[schema(example = 120.0)]
    pub x: f64,
    #[schema(example = 45.0)]
    pub y: f64,
}

/// Where the corridor sits in the client's world: the centre of
/// its start line at `origin`, its walking direction `+y` at `heading_deg`
/// counter-clockwise from the world's `+x`. With a frame every point of the
/// query and of the answer is a world point with both coordinates; radii,
/// danger, rewards and metrics do not change. The corridor's bounds cannot be
/// stated in this schema for world points: the server maps each point into
/// the corridor and checks them there (422 naming the point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FrameDto {
    /// The world coordinates of the centre of the corridor's start line, metres
    /// (each of magnitude ≤ 1e7).
    #[serde(deserialize_with = "object_only::object")]
    pub origin: WorldPointDto,
    /// Degrees counter-clockwise from the world's `+x` to the walking
    /// direction, in `[-360, 360]` (90 with origin (0, -12) is the corridor frame).
    #[schema(example = 30.0, minimum = -360.0, maximum = 360.0)]
    pub heading_deg: f64,
}

/// An obstacle: a disc the walker feels as dangerous (a puddle, a bin, a group
/// in conversation). Its radius is the reach of that felt effect, not only the
/// physical object. Obstacles may overlap each other and reach over the walls;
/// overlapping ones simply add their costs. Neither the start nor the goal may
/// lie strictly inside one (on its edge is allowed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ObstacleDto {
    /// Centre, metres across the corridor (0 is the centre line, positive
    /// to the walker's right), in `[-5, 5]`; with a frame the world `x` (the
    /// server checks the mapped centre).
    #[schema(example = -1.2)]
    pub x: f64,
    /// Centre, metres along the corridor (the start line is -12, the goal
    /// line 10), in `[-12, 10]`; with a frame the world `y`.
    #[schema(example = 0.0)]
    pub y: f64,
    /// Radius of the felt effect, metres, in `[0.5, 2]`.
    #[schema(example = 1.0, minimum = 0.5, maximum = 2.0)]
    pub radius: f64,
    /// How dangerous the obstacle feels, in `[0, 1]`. Entering it costs in
    /// proportion to the square of its danger (and to how deep the path goes);
    /// at 0 the obstacle costs nothing, so the policy and the optimiser may
    /// walk through it, while the Social Force Model, which knows no danger,
    /// still walks around it.
    #[schema(example = 0.8, minimum = 0.0, maximum = 1.0)]
    pub danger: f64,
}

/// Single weights to override on top of the preset; left-out keys keep the preset's value.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct WeightsPatch {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub shortest_path: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub direction_change: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub parallel: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub walking_side: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub boundary: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0, maximum = 1e6)]
    pub obstacle: Option<f64>,
}

impl WeightsPatch {
    /// The overrides per component (`None`: keep the preset's weight).
    pub fn components(&self) -> PerComponent<Option<f64>> {
        PerComponent {
            shortest_path: self.shortest_path,
            direction_change: self.direction_change,
            parallel: self.parallel,
            walking_side: self.walking_side,
            boundary: self.boundary,
            obstacle: self.obstacle,
        }
    }
}

/// A personality: a preset (default `default`) with optional overrides.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PersonalityDto {
    /// One of the presets of `GET /v1/personalities`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = "default", schema_with = preset_schema)]
    pub preset: Option<String>,
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub weights: Option<WeightsPatch>,
    /// The bias `b` of R1 (default 40).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 40.0, minimum = -1e9, maximum = 1e9)]
    pub bias: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub walking_side: Option<WalkingSide>,
    /// Walking speed, m/s, in `[0.01, 3]` (default: the preset's, 1.34 for
    /// `default`). It turns path lengths into the times `t` of the answer and
    /// never enters the reward.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = 1.34, minimum = 0.01, maximum = 3.0)]
    pub speed_mps: Option<f64>,
}

/// Which planner produces `path`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum PlannerKind {
    /// The PPO-trained policy (one ONNX forward pass).
    #[default]
    Policy,
    /// A per-request numerical optimiser of the reward (the reference optimum).
    Optimizer,
}

/// The schema of a start or a goal: `x` in the corridor, `y` left out, null or
/// exactly `y` (the OpenAPI form of [`EndPoint`] at that end).
fn end_point_schema(what: &str, y: f64) -> utoipa::openapi::schema::Object {
    use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder, SchemaType, Type};
    ObjectBuilder::new()
        .schema_type(Type::Object)
        .description(Some(format!(
            "The {what}: in the corridor frame `x` in metres across the corridor, in [-5, 5], and `y` left out or {y}. \
             With a `frame` both are the world point's coordinates and both are required; the corridor's bounds \
             cannot be stated here for world points, so the server maps the point into the corridor and checks \
             it there (it must lie within 0.001 m of the line y = {y})."
        )))
        .property(
            "x",
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .format(Some(utoipa::openapi::SchemaFormat::KnownFormat(
                    utoipa::openapi::KnownFormat::Double,
                )))
                .description(Some(
                    "Corridor frame: metres across, in [-5, 5]. With a frame: the world x.",
                ))
                .examples([-1.0]),
        )
        .required("x")
        .property(
            "y",
            ObjectBuilder::new()
                .schema_type(SchemaType::Array(vec![Type::Number, Type::Null]))
                .format(Some(utoipa::openapi::SchemaFormat::KnownFormat(
                    utoipa::openapi::KnownFormat::Double,
                )))
                .description(Some(format!(
                    "Corridor frame: must be {y} when given. With a frame: the world y, required."
                ))),
        )
        .additional_properties(Some(AdditionalProperties::FreeForm(false)))
        .build()
}

fn start_schema() -> utoipa::openapi::schema::Object {
    end_point_schema("start", START_Y_M)
}

fn goal_schema() -> utoipa::openapi::schema::Object {
    end_point_schema("goal", GOAL_Y_M)
}

/// A preset name: one of [`Preset::ALL`], or null for `default`.
fn preset_schema() -> utoipa::openapi::schema::Schema {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
    let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
    OneOfBuilder::new()
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .item(
            ObjectBuilder::new()
                .schema_type(Type::String)
                .description(Some("One of the presets of `GET /v1/personalities`."))
                .enum_values(Some(names))
                .examples(["default"]),
        )
        .build()
        .into()
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

/// `POST /v1/plan`: plan one walker's path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    /// Where the corridor sits in the world; with it every point in and out
    /// is a world point. Left out: the corridor frame.
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub frame: Option<FrameDto>,
    #[serde(deserialize_with = "object_only::object")]
    #[schema(schema_with = start_schema)]
    pub start: EndPoint,
    #[serde(deserialize_with = "object_only::object")]
    #[schema(schema_with = goal_schema)]
    pub goal: EndPoint,
    /// A single obstacle: the one-element form of `obstacles`. Give one form
    /// or the other; a request with both is refused (422 naming `/obstacle`).
    /// Errors about it are named `/obstacle/...`.
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub obstacle: Option<ObstacleDto>,
    /// The scene's obstacles: up to 16, in the client's order, which every
    /// answer keeps (`metrics.obstacle_clearances_m` has one entry per
    /// obstacle, in this order; errors name an entry as `/obstacles/3/...`).
    /// The reward's obstacle term adds up over all of them. Left out, `null`
    /// or `[]`: no obstacles. The policy planner takes only as many obstacles
    /// of danger above 0 as its model declares (`max_obstacles` in
    /// `GET /v1/models`); the optimiser takes any number.
    #[serde(
        default,
        deserialize_with = "object_only::opt_objects",
        skip_serializing_if = "Option::is_none"
    )]
    #[schema(max_items = 16)]
    pub obstacles: Option<Vec<ObstacleDto>>,
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub personality: Option<PersonalityDto>,
    /// `policy` (default) or `optimizer`.
    #[serde(default)]
    pub planner: PlannerKind,
    /// Also run the Social Force Model baseline and return it under `sfm`.
    #[serde(default)]
    pub sfm: bool,
    /// With `sfm`: `false` leaves the simulated `trajectory` (about 27 kB of JSON) out of the `sfm` answer; its 12-point path, reward and metrics stay.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    #[schema(default = true)]
    pub sfm_trajectory: bool,
    /// A model id from `GET /v1/models` (policy planner only); default: the server's default model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_length = 1, max_length = 128)]
    pub model: Option<String>,
}

/// `POST /v1/evaluate`: score a given 12-point path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaluateRequest {
    /// Where the corridor sits in the world; with it every point in and out
    /// is a world point. Left out: the corridor frame.
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub frame: Option<FrameDto>,
    #[serde(deserialize_with = "object_only::object")]
    #[schema(schema_with = start_schema)]
    pub start: EndPoint,
    #[serde(deserialize_with = "object_only::object")]
    #[schema(schema_with = goal_schema)]
    pub goal: EndPoint,
    /// A single obstacle: the one-element form of `obstacles`. Give one form
    /// or the other; a request with both is refused (422 naming `/obstacle`).
    /// Errors about it are named `/obstacle/...`.
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub obstacle: Option<ObstacleDto>,
    /// The scene's obstacles: up to 16, in the client's order, which every
    /// answer keeps (`metrics.obstacle_clearances_m` has one entry per
    /// obstacle, in this order; errors name an entry as `/obstacles/3/...`).
    /// The reward's obstacle term adds up over all of them. Left out, `null`
    /// or `[]`: no obstacles. The policy planner takes only as many obstacles
    /// of danger above 0 as its model declares (`max_obstacles` in
    /// `GET /v1/models`); the optimiser takes any number.
    #[serde(
        default,
        deserialize_with = "object_only::opt_objects",
        skip_serializing_if = "Option::is_none"
    )]
    #[schema(max_items = 16)]
    pub obstacles: Option<Vec<ObstacleDto>>,
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub personality: Option<PersonalityDto>,
    /// 12 points: the start, one on each node line y = -10, -8, …, 8, the goal
    /// (with a frame: world points, each within 0.001 m of its line once
    /// mapped into the corridor). A `t` on a point is ignored.
    #[serde(deserialize_with = "object_only::objects")]
    #[schema(min_items = 12, max_items = 12)]
    pub path: Vec<PointDto>,
}

/// `POST /v1/plan/batch`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchRequest {
    /// At least one; at most the server's batch limit (10 000 by default), of which at most the optimiser limit (256 by default) with `planner: optimizer`.
    #[serde(deserialize_with = "object_only::batch_objects")]
    #[schema(min_items = 1, max_items = 10_000)]
    pub queries: Vec<PlanRequest>,
}

/// The model that planned a path.
// Shared strings: a batch names the same model in every result, and cloning
// these costs no allocation.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct ModelRef {
    #[schema(value_type = String)]
    pub id: std::sync::Arc<str>,
    #[schema(value_type = String)]
    pub sha256: std::sync::Arc<str>,
}

/// The SFM baseline's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SfmResultDto {
    /// The simulated trajectory, one point per step of 0.05 s; left out when the query says `"sfm_trajectory": false`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trajectory: Vec<TimedPoint>,
    /// The trajectory resampled onto the 12-point form (x where it crosses
    /// each node line), with the simulated time of each crossing (0 at the
    /// start, the time the walk stopped at the goal).
    pub path: Vec<TimedPoint>,
    pub reward: Reward,
    pub metrics: Metrics,
    /// Whether the walker got within 0.25 m of the goal or to the goal line before 60 s.
    pub reached_goal: bool,
}

/// The answer to `POST /v1/plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlanResponse {
    pub planner: PlannerKind,
    /// The model used (policy planner, or the optimiser's seed), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelRef>,
    /// 12 points: start, ten nodes, goal, each with the time the walker
    /// reaches it at its personality's `speed_mps`.
    pub path: Vec<TimedPoint>,
    pub reward: Reward,
    pub metrics: Metrics,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sfm: Option<SfmResultDto>,
}

/// The answer to `POST /v1/plan/batch`, in the order of the queries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct BatchResponse {
    pub results: Vec<PlanResponse>,
}

/// The answer to `POST /v1/evaluate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EvaluateResponse {
    /// The evaluated points in the query's frame, with the time the walker
    /// reaches each at its personality's `speed_mps`.
    pub path: Vec<TimedPoint>,
    pub reward: Reward,
    pub metrics: Metrics,
}

/// One preset as served at `GET /v1/personalities`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PresetDto {
    #[schema(example = "default")]
    pub name: String,
    pub description: String,
    pub weights: Weights,
    pub bias: f64,
    pub walking_side: WalkingSide,
    /// Walking speed, m/s: turns path lengths into times.
    #[schema(example = 1.34)]
    pub speed_mps: f64,
}

/// `GET /v1/personalities`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PersonalitiesResponse {
    pub presets: Vec<PresetDto>,
}

impl PersonalitiesResponse {
    pub fn all() -> Self {
        PersonalitiesResponse {
            presets: Preset::ALL
                .iter()
                .map(|&p| {
                    let q = p.personality();
                    PresetDto {
                        name: p.name().to_string(),
                        description: p.description().to_string(),
                        weights: q.weights,
                        bias: q.bias,
                        walking_side: q.walking_side,
                        speed_mps: p.speed_mps(),
                    }
                })
                .collect(),
        }
    }
}

// ---------------------------------------------------------------------------
// Parsing into domain types.

/// A validated plan request.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanQuery {
    pub scene: Scene,
    pub personality: Personality,
    /// Walking speed, m/s: the times `t` of the answer's path.
    pub speed_mps: f64,
    /// The world frame of the query's points and of its answer, if any.
    pub frame: Option<Frame>,
    pub planner: PlannerKind,
    pub sfm: bool,
    /// With `sfm`: whether its answer carries the simulated trajectory.
    pub sfm_trajectory: bool,
    pub model: Option<String>,
}

/// A validated evaluate request.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluateQuery {
    pub scene: Scene,
    pub personality: Personality,
    pub speed_mps: f64,
    pub frame: Option<Frame>,
    pub path: Path,
}

fn check_end_y(e: &mut ValidationError, name: &str, p: &EndPoint, want: f64) {
    if let Some(y) = p.y
        && y != want
    {
        e.push(
            format!("/{name}/y"),
            format!(
                "the {name} lies on the line y = {want}; leave y out or set it to {want} (got {y})"
            ),
        );
    }
}

/// The frame of a request, its errors under `/frame`.
fn parse_frame(dto: Option<&FrameDto>) -> Result<Option<Frame>, ValidationError> {
    dto.map(|f| Frame::new(f.origin.x, f.origin.y, f.heading_deg).map_err(|e| e.prefixed("/frame")))
        .transpose()
}

/// Re-points range errors on mapped corridor coordinates (`…/x`, `…/y`) at the
/// world point itself: with a frame the client sent no corridor `x` to blame.
fn reframed(e: ValidationError) -> ValidationError {
    ValidationError {
        errors: e
            .errors
            .into_iter()
            .map(|mut fe| {
                let axis = if fe.pointer.ends_with("/x") {
                    Some("x (across)")
                } else if fe.pointer.ends_with("/y") {
                    Some("y (along)")
                } else {
                    None
                };
                if let Some(axis) = axis {
                    fe.pointer.truncate(fe.pointer.len() - 2);
                    fe.message = format!("mapped into the corridor frame, {axis} {}", fe.message);
                }
                fe
            })
            .collect(),
    }
}

/// A world point mapped into the corridor and put on the line `y = want`, if
/// it lies within [`LINE_TOLERANCE_M`] of it; farther off is an error at
/// `pointer` saying how far.
fn onto_line(
    e: &mut ValidationError,
    frame: &Frame,
    pointer: &str,
    what: &str,
    (wx, wy): (f64, f64),
    want: f64,
) -> Option<f64> {
    let (x, y) = frame.to_corridor(wx, wy);
    let off = y - want;
    if off.is_finite() && off.abs() <= LINE_TOLERANCE_M {
        Some(x)
    } else {
        let side = if off < 0.0 { "short of" } else { "past" };
        e.push(
            pointer,
            format!(
                "mapped into the corridor frame this point lies {:.6} m {side} {what} (corridor y = {y}, want {want}); points within {LINE_TOLERANCE_M} m of it are put on it: check the frame and the point",
                off.abs()
            ),
        );
        None
    }
}

/// The corridor `x` of a start or goal: as given without a frame, mapped and
/// put on its line with one.
fn end_x(
    e: &mut ValidationError,
    frame: Option<&Frame>,
    name: &str,
    p: &EndPoint,
    want: f64,
) -> Option<f64> {
    let Some(frame) = frame else {
        check_end_y(e, name, p, want);
        return Some(p.x);
    };
    let Some(wy) = p.y else {
        e.push(
            format!("/{name}/y"),
            format!("with a frame the {name} is a world point: give both x and y"),
        );
        return None;
    };
    let line = if name == "start" {
        "the start line"
    } else {
        "the goal line"
    };
    onto_line(e, frame, &format!("/{name}"), line, (p.x, wy), want)
}

fn parse_scene(
    frame: Option<&Frame>,
    start: &EndPoint,
    goal: &EndPoint,
    obstacle: Option<&ObstacleDto>,
    obstacles: Option<&[ObstacleDto]>,
) -> Result<Scene, ValidationError> {
    let mut e = ValidationError::new();
    let start_x = end_x(&mut e, frame, "start", start, START_Y_M);
    let goal_x = end_x(&mut e, frame, "goal", goal, GOAL_Y_M);
    if obstacle.is_some() && obstacles.is_some() {
        e.push(
            "/obstacle",
            "give either \"obstacle\" (one obstacle) or \"obstacles\" (a list of up to 16), not both: move this obstacle into the \"obstacles\" list",
        );
    }
    // The one-element form names its obstacle `/obstacle`, the list `/obstacles/i`.
    let (dtos, base, indexed): (&[ObstacleDto], &str, bool) = match (obstacle, obstacles) {
        (_, Some(list)) => (list, "/obstacles", true),
        (Some(one), None) => (std::slice::from_ref(one), "/obstacle", false),
        (None, None) => (&[], "/obstacles", true),
    };
    if dtos.len() > MAX_OBSTACLES {
        e.push(
            "/obstacles",
            format!(
                "at most {MAX_OBSTACLES} obstacles per scene; got {}. Merge nearby obstacles into one, or drop those far from the walker's way",
                dtos.len()
            ),
        );
        return Err(e);
    }
    let fix = |err: ValidationError| if frame.is_some() { reframed(err) } else { err };
    let mut parsed = Vec::with_capacity(dtos.len());
    for (i, o) in dtos.iter().enumerate() {
        let (x, y) = match frame {
            Some(f) => f.to_corridor(o.x, o.y),
            None => (o.x, o.y),
        };
        match Obstacle::new(x, y, o.radius, o.danger) {
            Ok(o) => parsed.push(o),
            Err(oe) => {
                let prefix = if indexed {
                    format!("{base}/{i}")
                } else {
                    base.to_string()
                };
                e.extend(fix(oe.prefixed(&prefix)));
            }
        }
    }
    let (Some(start_x), Some(goal_x)) = (start_x, goal_x) else {
        return Err(e);
    };
    if parsed.len() < dtos.len() {
        // Bad obstacles: still check the ends' own ranges.
        if let Err(se) = Scene::new(start_x, goal_x, &[]) {
            e.extend(fix(se));
        }
        return Err(e);
    }
    match Scene::with_pointers(start_x, goal_x, &parsed, base, indexed) {
        Ok(scene) => e.into_result(scene),
        Err(se) => {
            e.extend(fix(se));
            Err(e)
        }
    }
}

/// The personality of a request: the preset (default `default`) with overrides.
pub fn parse_personality(dto: Option<&PersonalityDto>) -> Result<Personality, ValidationError> {
    let Some(dto) = dto else {
        return Ok(Personality::default());
    };
    let preset = parse_preset(dto)?;
    let base = preset.personality();
    let mut w = base.weights;
    if let Some(patch) = &dto.weights {
        w = w.zip(patch.components()).map(|(w, p)| p.unwrap_or(w));
    }
    Personality::new(
        w,
        dto.bias.unwrap_or(base.bias),
        dto.walking_side.unwrap_or(base.walking_side),
    )
}

fn parse_preset(dto: &PersonalityDto) -> Result<Preset, ValidationError> {
    match dto.preset.as_deref() {
        None => Ok(Preset::Default),
        Some(name) => Preset::from_name(name).ok_or_else(|| {
            let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
            ValidationError::single(
                "/personality/preset",
                format!(
                    "unknown preset {name:?}; use one of {} (see GET /v1/personalities)",
                    names.join(", ")
                ),
            )
        }),
    }
}

/// The personality and the walking speed of a request (the preset's speed
/// unless `speed_mps` overrides it).
fn parse_walker(dto: Option<&PersonalityDto>) -> Result<(Personality, f64), ValidationError> {
    let personality = parse_personality(dto);
    let speed = match dto {
        None => Ok(Preset::Default.speed_mps()),
        Some(d) => match (d.speed_mps, parse_preset(d)) {
            (Some(v), _) => check_speed(v),
            (None, Ok(p)) => Ok(p.speed_mps()),
            // The unknown preset is reported by `parse_personality`.
            (None, Err(_)) => Ok(Preset::Default.speed_mps()),
        },
    };
    match (personality, speed) {
        (Ok(p), Ok(v)) => Ok((p, v)),
        (p, v) => {
            let mut e = ValidationError::new();
            if let Err(pe) = p {
                e.extend(pe);
            }
            if let Err(ve) = v {
                e.extend(ve);
            }
            Err(e)
        }
    }
}

impl TryFrom<&PlanRequest> for PlanQuery {
    type Error = ValidationError;

    fn try_from(r: &PlanRequest) -> Result<Self, ValidationError> {
        // Without a valid frame the points mean nothing: report the frame alone.
        let frame = parse_frame(r.frame.as_ref())?;
        let scene = parse_scene(
            frame.as_ref(),
            &r.start,
            &r.goal,
            r.obstacle.as_ref(),
            r.obstacles.as_deref(),
        );
        let walker = parse_walker(r.personality.as_ref());
        let mut e = ValidationError::new();
        if let Some(m) = &r.model
            && (m.is_empty() || m.len() > 128)
        {
            e.push(
                "/model",
                "must be a model id of 1 to 128 characters (see GET /v1/models)",
            );
        }
        match (scene, walker) {
            (Ok(scene), Ok((personality, speed_mps))) => e.into_result(PlanQuery {
                scene,
                personality,
                speed_mps,
                frame,
                planner: r.planner,
                sfm: r.sfm,
                sfm_trajectory: r.sfm_trajectory,
                model: r.model.clone(),
            }),
            (s, p) => {
                if let Err(se) = s {
                    e.extend(se);
                }
                if let Err(pe) = p {
                    e.extend(pe);
                }
                Err(e)
            }
        }
    }
}

/// The 12 points of an evaluated path in the corridor frame: as given without
/// a frame; with one mapped, each put on its line within 0.001 m (the ends
/// also onto the scene's start and goal), farther off named.
fn path_in_corridor(
    e: &mut ValidationError,
    frame: Option<&Frame>,
    scene: Option<&Scene>,
    path: &[PointDto],
) -> Vec<(f64, f64)> {
    let Some(frame) = frame else {
        return path.iter().map(|p| (p.x, p.y)).collect();
    };
    path.iter()
        .enumerate()
        .map(|(k, p)| {
            let want = node_y(k.min(NODE_COUNT - 1));
            let what = match k {
                0 => "the start line".to_string(),
                k if k == NODE_COUNT - 1 => "the goal line".to_string(),
                _ => format!("node line y = {want}"),
            };
            let pointer = format!("/path/{k}");
            let mut x = onto_line(e, frame, &pointer, &what, (p.x, p.y), want).unwrap_or(f64::NAN);
            if let Some(scene) = scene {
                let end = match k {
                    0 => Some(scene.start().x),
                    k if k == NODE_COUNT - 1 => Some(scene.goal().x),
                    _ => None,
                };
                if let Some(end_x) = end
                    && (x - end_x).abs() <= LINE_TOLERANCE_M
                {
                    x = end_x;
                }
            }
            (x, want)
        })
        .collect()
}

impl TryFrom<&EvaluateRequest> for EvaluateQuery {
    type Error = ValidationError;

    fn try_from(r: &EvaluateRequest) -> Result<Self, ValidationError> {
        let frame = parse_frame(r.frame.as_ref())?;
        let scene = parse_scene(
            frame.as_ref(),
            &r.start,
            &r.goal,
            r.obstacle.as_ref(),
            r.obstacles.as_deref(),
        );
        let walker = parse_walker(r.personality.as_ref());
        let mut e = ValidationError::new();
        let path = if r.path.len() != NODE_COUNT {
            e.push(
                "/path",
                format!(
                    "must have exactly {NODE_COUNT} points (start, ten nodes on y = -10, -8, …, 8, goal); got {}",
                    r.path.len()
                ),
            );
            None
        } else {
            let mut pe = ValidationError::new();
            let pts = path_in_corridor(&mut pe, frame.as_ref(), scene.as_ref().ok(), &r.path);
            match (&scene, pe.is_empty()) {
                (Ok(scene), true) => Path::from_points(scene, &pts)
                    .map_err(|pe| e.extend(if frame.is_some() { reframed(pe) } else { pe }))
                    .ok(),
                _ => {
                    e.extend(pe);
                    None
                }
            }
        };
        match (scene, walker, path) {
            (Ok(scene), Ok((personality, speed_mps)), Some(path)) if e.is_empty() => {
                Ok(EvaluateQuery {
                    scene,
                    personality,
                    speed_mps,
                    frame,
                    path,
                })
            }
            (s, p, _) => {
                let mut all = ValidationError::new();
                if let Err(se) = s {
                    all.extend(se);
                }
                if let Err(pe) = p {
                    all.extend(pe);
                }
                all.extend(e);
                Err(all)
            }
        }
    }
}

/// Validates every query of a batch; all or nothing. Pointers are
/// `/queries/<i>/...`.
pub fn parse_batch(r: &BatchRequest, limit: usize) -> Result<Vec<PlanQuery>, ValidationError> {
    if r.queries.is_empty() {
        return Err(ValidationError::single(
            "/queries",
            "must hold at least one plan request",
        ));
    }
    if r.queries.len() > limit {
        return Err(ValidationError::single(
            "/queries",
            format!(
                "holds {} queries; at most {limit} are allowed per batch: split it into several requests",
                r.queries.len()
            ),
        ));
    }
    let mut e = ValidationError::new();
    let mut out = Vec::with_capacity(r.queries.len());
    for (i, q) in r.queries.iter().enumerate() {
        match PlanQuery::try_from(q) {
            Ok(q) => out.push(q),
            Err(qe) => e.extend(qe.prefixed(&format!("/queries/{i}"))),
        }
    }
    e.into_result(out)
}

/// The points of a path as an answer gives them: in `frame`'s world (or the
/// corridor frame), each with the time the walker reaches it at `speed_mps`
/// (`t_0 = 0`, `t_{i+1} = t_i + ‖p_i‖ / speed_mps`, lengths in the corridor).
pub fn timed_path(path: &Path, speed_mps: f64, frame: Option<&Frame>) -> Vec<TimedPoint> {
    let nodes = path.nodes();
    let mut t = 0.0;
    nodes
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i > 0 {
                t += (p - nodes[i - 1]).norm() / speed_mps;
            }
            let (x, y) = crate::frame::to_world(frame, p.x, p.y);
            TimedPoint { x, y, t }
        })
        .collect()
}

/// Points of a path as the API returns them, in the corridor frame, without times.
pub fn path_points(path: &Path) -> Vec<PointDto> {
    path.nodes().iter().map(|&p| p.into()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(json: &str) -> PlanRequest {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn every_number_is_read_as_the_f64_it_names() {
        // serde_json without its float_roundtrip feature reads some 17-digit
        // numbers one ulp off (this one, an answer's own, among them): a
        // plan's path posted back would not be the plan's path.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut texts = vec!["-1.6442447900772095".to_string()];
        texts.extend((0..20_000).map(|_| rng.random_range(-4.5..4.5f64).to_string()));
        let off: Vec<&String> = texts
            .iter()
            .filter(|t| {
                let body = format!(r#"{{"start":{{"x":{t}}},"goal":{{"x":0}}}}"#);
                let r: PlanRequest = crate::error::from_json_slice(body.as_bytes()).unwrap();
                r.start.x.to_bits() != t.parse::<f64>().unwrap().to_bits()
            })
            .collect();
        assert!(
            off.is_empty(),
            "{} of {} read off: {:?}",
            off.len(),
            texts.len(),
            &off[..off.len().min(5)]
        );
    }

    #[test]
    fn the_minimal_request_uses_the_default_personality_and_the_policy() {
        let q = PlanQuery::try_from(&req(r#"{"start":{"x":-1},"goal":{"x":-2}}"#)).unwrap();
        assert_eq!(q.planner, PlannerKind::Policy);
        assert_eq!(q.personality, Personality::default());
        assert!(!q.sfm);
    }

    #[test]
    fn overrides_apply_on_top_of_the_preset() {
        let q = PlanQuery::try_from(&req(
            r#"{"start":{"x":-1},"goal":{"x":-2},"personality":{"preset":"cautious","weights":{"obstacle":0.2},"walking_side":"right"}}"#,
        ))
        .unwrap();
        assert_eq!(q.personality.weights.obstacle, 0.2);
        assert_eq!(q.personality.weights.boundary, 0.0015);
        assert_eq!(q.personality.walking_side, WalkingSide::Right);
    }

    #[test]
    fn every_bad_field_is_named() {
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":-7,"y":3},"goal":{"x":0},"obstacle":{"x":0,"y":0,"radius":9,"danger":0.5},"personality":{"preset":"nope"}}"#,
        ))
        .unwrap_err();
        let pointers: Vec<_> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(
            pointers,
            [
                "/start/y",
                "/obstacle/radius",
                "/start/x",
                "/personality/preset"
            ]
        );
    }

    #[test]
    fn unknown_fields_are_refused_rather_than_ignored() {
        let r: Result<PlanRequest, _> =
            serde_json::from_str(r#"{"start":{"x":0},"goal":{"x":0},"obstacls":[]}"#);
        assert!(r.unwrap_err().to_string().contains("unknown field"));
    }

    #[test]
    fn several_obstacles_are_kept_in_order_and_a_bad_entry_is_named_by_index() {
        let q = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":1,"danger":0.5},{"x":-2,"y":3,"radius":0.5,"danger":1}]}"#,
        ))
        .unwrap();
        let xs: Vec<f64> = q.scene.obstacles().iter().map(|o| o.center.x).collect();
        assert_eq!(xs, [1.0, -2.0]);
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":3,"danger":0.5}]}"#,
        ))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/obstacles/3/radius");
    }

    #[test]
    fn both_obstacle_forms_at_once_are_refused_naming_obstacle() {
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacle":{"x":1,"y":0,"radius":1,"danger":0.5},"obstacles":[]}"#,
        ))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/obstacle");
    }

    #[test]
    fn an_end_inside_a_listed_obstacle_names_it_and_the_one_element_form_names_obstacle() {
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":4,"y":0,"radius":1,"danger":0.5},{"x":0,"y":9.5,"radius":1,"danger":0.5}]}"#,
        ))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/goal");
        assert!(err.errors[0].message.contains("/obstacles/1"));
        let err = PlanQuery::try_from(&req(
            r#"{"start":{"x":0},"goal":{"x":0},"obstacle":{"x":0,"y":9.5,"radius":1,"danger":0.5}}"#,
        ))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/goal");
        assert!(err.errors[0].message.contains("obstacle /obstacle "));
    }

    #[test]
    fn seventeen_obstacles_are_refused_naming_the_list() {
        let one = r#"{"x":1,"y":0,"radius":1,"danger":0.5}"#;
        let list = vec![one; 17].join(",");
        let err = PlanQuery::try_from(&req(&format!(
            r#"{{"start":{{"x":0}},"goal":{{"x":0}},"obstacles":[{list}]}}"#
        )))
        .unwrap_err();
        assert_eq!(err.errors[0].pointer, "/obstacles");
    }

    #[test]
    fn batch_errors_carry_the_query_index() {
        let b: BatchRequest = serde_json::from_str(
            r#"{"queries":[{"start":{"x":0},"goal":{"x":0}},{"start":{"x":9},"goal":{"x":0}}]}"#,
        )
        .unwrap();
        let err = parse_batch(&b, 10).unwrap_err();
        assert_eq!(err.errors[0].pointer, "/queries/1/start/x");
        assert!(
            parse_batch(&b, 1).unwrap_err().errors[0]
                .message
                .contains("at most 1")
        );
    }
}
