//! The JSON of docs/model.md §11: request and response types shared, unchanged, by the
//! CLI and the HTTP server, and their parsing into validated domain types.
//!
//! Parse, don't validate: a raw request (`*Request`) becomes a [`PlanQuery`] or
//! an [`EvaluateQuery`] through `TryFrom`, which collects *every* problem with a
//! JSON pointer and a message that says how to fix it. Unknown fields are
//! rejected, so nothing a user sent is silently ignored.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::error::ValidationError;
use crate::path::{NODE_COUNT, Path};
use crate::personality::{COMPONENT_KEYS, Personality, Preset, WalkingSide, Weights};
use crate::reward::{Evaluation, Metrics, Reward};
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

/// A start or goal: `y` may be left out (it is -12 for the start, 10 for the goal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EndPoint {
    /// Metres across the corridor, in `[-5, 5]`.
    #[schema(example = -1.0, minimum = -5.0, maximum = 5.0)]
    pub x: f64,
    /// Must be -12 for the start and 10 for the goal when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
}

/// A point of the corridor frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PointDto {
    #[schema(example = -1.0)]
    pub x: f64,
    #[schema(example = -12.0)]
    pub y: f64,
}

impl From<Point> for PointDto {
    fn from(p: Point) -> Self {
        PointDto { x: p.x, y: p.y }
    }
}

/// A point of a simulated trajectory with its time stamp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TimedPoint {
    pub x: f64,
    pub y: f64,
    /// Seconds since the start.
    pub t: f64,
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
    /// to the walker's right), in `[-5, 5]`.
    #[schema(example = -1.2, minimum = -5.0, maximum = 5.0)]
    pub x: f64,
    /// Centre, metres along the corridor (the start line is -12, the goal
    /// line 10), in `[-12, 10]`.
    #[schema(example = 0.0, minimum = -12.0, maximum = 10.0)]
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
            "The {what}: `x` in metres across the corridor; `y` may be left out (it is {y})."
        )))
        .property(
            "x",
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .format(Some(utoipa::openapi::SchemaFormat::KnownFormat(
                    utoipa::openapi::KnownFormat::Double,
                )))
                .minimum(Some(-crate::scene::WALL_X_M))
                .maximum(Some(crate::scene::WALL_X_M))
                .examples([-1.0]),
        )
        .required("x")
        .property(
            "y",
            // minimum = maximum: the one value (an enum of a number and null
            // is beyond some SDK generators).
            ObjectBuilder::new()
                .schema_type(SchemaType::Array(vec![Type::Number, Type::Null]))
                .format(Some(utoipa::openapi::SchemaFormat::KnownFormat(
                    utoipa::openapi::KnownFormat::Double,
                )))
                .description(Some(format!("Must be {y} when given.")))
                .minimum(Some(y))
                .maximum(Some(y)),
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
    /// 12 points: the start, one on each node line y = -10, -8, …, 8, the goal.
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
    /// The trajectory resampled onto the 12-point form (x where it crosses each node line).
    pub path: Vec<PointDto>,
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
    /// 12 points: start, ten nodes, goal.
    pub path: Vec<PointDto>,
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
pub type EvaluateResponse = Evaluation;

/// One preset as served at `GET /v1/personalities`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PresetDto {
    #[schema(example = "default")]
    pub name: String,
    pub description: String,
    pub weights: Weights,
    pub bias: f64,
    pub walking_side: WalkingSide,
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

fn parse_scene(
    start: &EndPoint,
    goal: &EndPoint,
    obstacle: Option<&ObstacleDto>,
    obstacles: Option<&[ObstacleDto]>,
) -> Result<Scene, ValidationError> {
    let mut e = ValidationError::new();
    check_end_y(&mut e, "start", start, START_Y_M);
    check_end_y(&mut e, "goal", goal, GOAL_Y_M);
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
    let mut parsed = Vec::with_capacity(dtos.len());
    for (i, o) in dtos.iter().enumerate() {
        match Obstacle::new(o.x, o.y, o.radius, o.danger) {
            Ok(o) => parsed.push(o),
            Err(oe) => {
                let prefix = if indexed {
                    format!("{base}/{i}")
                } else {
                    base.to_string()
                };
                e.extend(oe.prefixed(&prefix));
            }
        }
    }
    if parsed.len() < dtos.len() {
        // Bad obstacles: still check the ends' own ranges.
        if let Err(se) = Scene::new(start.x, goal.x, &[]) {
            e.extend(se);
        }
        return Err(e);
    }
    match Scene::with_pointers(start.x, goal.x, &parsed, base, indexed) {
        Ok(scene) => e.into_result(scene),
        Err(se) => {
            e.extend(se);
            Err(e)
        }
    }
}

/// The personality of a request: the preset (default `default`) with overrides.
pub fn parse_personality(dto: Option<&PersonalityDto>) -> Result<Personality, ValidationError> {
    let Some(dto) = dto else {
        return Ok(Personality::default());
    };
    let preset = match dto.preset.as_deref() {
        None => Preset::Default,
        Some(name) => Preset::from_name(name).ok_or_else(|| {
            let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
            ValidationError::single(
                "/personality/preset",
                format!(
                    "unknown preset {name:?}; use one of {} (see GET /v1/personalities)",
                    names.join(", ")
                ),
            )
        })?,
    };
    let base = preset.personality();
    let mut w = base.weights.as_array();
    if let Some(patch) = &dto.weights {
        let patch = [
            patch.shortest_path,
            patch.direction_change,
            patch.parallel,
            patch.walking_side,
            patch.boundary,
            patch.obstacle,
        ];
        for (slot, value) in w.iter_mut().zip(patch) {
            if let Some(v) = value {
                *slot = v;
            }
        }
    }
    debug_assert_eq!(COMPONENT_KEYS.len(), w.len());
    Personality::new(
        Weights::from_array(w),
        dto.bias.unwrap_or(base.bias),
        dto.walking_side.unwrap_or(base.walking_side),
    )
}

impl TryFrom<&PlanRequest> for PlanQuery {
    type Error = ValidationError;

    fn try_from(r: &PlanRequest) -> Result<Self, ValidationError> {
        let scene = parse_scene(
            &r.start,
            &r.goal,
            r.obstacle.as_ref(),
            r.obstacles.as_deref(),
        );
        let personality = parse_personality(r.personality.as_ref());
        let mut e = ValidationError::new();
        if let Some(m) = &r.model
            && (m.is_empty() || m.len() > 128)
        {
            e.push(
                "/model",
                "must be a model id of 1 to 128 characters (see GET /v1/models)",
            );
        }
        match (scene, personality) {
            (Ok(scene), Ok(personality)) => e.into_result(PlanQuery {
                scene,
                personality,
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

impl TryFrom<&EvaluateRequest> for EvaluateQuery {
    type Error = ValidationError;

    fn try_from(r: &EvaluateRequest) -> Result<Self, ValidationError> {
        let scene = parse_scene(
            &r.start,
            &r.goal,
            r.obstacle.as_ref(),
            r.obstacles.as_deref(),
        );
        let personality = parse_personality(r.personality.as_ref());
        let mut e = ValidationError::new();
        let path = match &scene {
            Ok(scene) => {
                let pts: Vec<(f64, f64)> = r.path.iter().map(|p| (p.x, p.y)).collect();
                Path::from_points(scene, &pts)
                    .map_err(|pe| e.extend(pe))
                    .ok()
            }
            Err(_) => {
                if r.path.len() != NODE_COUNT {
                    e.push(
                        "/path",
                        format!(
                            "must have exactly {NODE_COUNT} points; got {}",
                            r.path.len()
                        ),
                    );
                }
                None
            }
        };
        match (scene, personality, path) {
            (Ok(scene), Ok(personality), Some(path)) if e.is_empty() => Ok(EvaluateQuery {
                scene,
                personality,
                path,
            }),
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

/// Points of a path as the API returns them.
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
