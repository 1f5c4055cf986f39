//! The scene of a request: its start and goal, its obstacles, the points of a
//! path sent in, and the world frame they may be given in, as the client
//! writes them (docs/model.md §11), with their OpenAPI schemas.
//!
//! [`scene_request!`] writes the seven fields a plan and an evaluation share
//! (frame, start, goal, obstacle, obstacles, depart_s, personality) once;
//! [`ScenePart`] borrows them for the one parser of that part.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::object_only;
use super::personality::PersonalityDto;
use crate::scene::{GOAL_Y_M, Point, START_Y_M};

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
#[schema(as = Point)]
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

/// A world point, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = WorldPoint)]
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
#[schema(as = Frame)]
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
#[schema(as = Obstacle)]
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
    /// Its constant velocity, m/s (a world vector with a frame); left out or
    /// zero: a still obstacle. A moving obstacle's `x` and `y` are where its
    /// centre is at clock time 0 (it is at `centre + t·velocity` at clock
    /// time `t`), anywhere within 100 km in each coordinate: it may come from a side
    /// street or arrive later. Every sample of a path is scored against
    /// where the obstacle is when the walker gets there.
    #[serde(
        default,
        deserialize_with = "object_only::opt_object",
        skip_serializing_if = "Option::is_none"
    )]
    pub velocity: Option<VelocityDto>,
}

/// A velocity, metres per second: in the corridor frame, or a world vector
/// with a `frame` (turned into the corridor by rotation alone). At most 15
/// m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Velocity)]
pub struct VelocityDto {
    /// Metres per second along `x` (across the corridor, or the world's `x`).
    #[schema(example = -4.0)]
    pub x: f64,
    /// Metres per second along `y` (along the corridor, or the world's `y`).
    #[schema(example = 0.0)]
    pub y: f64,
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

/// The OpenAPI schema `Start`: an [`EndPoint`] at the start line (its own
/// named schema, so that a generated client names it too).
pub struct StartSchema;

/// The OpenAPI schema `Goal`: an [`EndPoint`] at the goal line.
pub struct GoalSchema;

impl utoipa::PartialSchema for StartSchema {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        end_point_schema("start", START_Y_M).into()
    }
}

impl utoipa::ToSchema for StartSchema {
    fn name() -> std::borrow::Cow<'static, str> {
        "Start".into()
    }
}

impl utoipa::PartialSchema for GoalSchema {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        end_point_schema("goal", GOAL_Y_M).into()
    }
}

impl utoipa::ToSchema for GoalSchema {
    fn name() -> std::borrow::Cow<'static, str> {
        "Goal".into()
    }
}

/// Declares a request type whose body opens with the seven fields of its
/// scene (`frame`, `start`, `goal`, `obstacle`, `obstacles`, `depart_s`,
/// `personality`),
/// written once here, followed by the type's own fields; it also gives the
/// type `scene_part()`, the [`ScenePart`] that one parser reads for every such
/// request.
///
/// Why not a `#[serde(flatten)]` struct: serde reads a flattened struct
/// through its buffered `Content`, where `deny_unknown_fields`, the
/// object-only readers and serde_path_to_error's pointers do not reach, and
/// utoipa writes it as an `allOf`: the problem documents and the OpenAPI
/// document would change. The derives here see the same struct as if the
/// seven fields were written out in it.
macro_rules! scene_request {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $($(#[$field_meta:meta])* pub $field:ident: $ty:ty,)*
        }
    ) => {
        $(#[$meta])*
        pub struct $name {
            /// Where the corridor sits in the world; with it every point in and out
            /// is a world point. Left out: the corridor frame.
            #[serde(
                default,
                deserialize_with = "crate::api::object_only::opt_object",
                skip_serializing_if = "Option::is_none"
            )]
            pub frame: Option<crate::api::FrameDto>,
            #[serde(deserialize_with = "crate::api::object_only::object")]
            #[schema(value_type = crate::api::scene::StartSchema)]
            pub start: crate::api::EndPoint,
            #[serde(deserialize_with = "crate::api::object_only::object")]
            #[schema(value_type = crate::api::scene::GoalSchema)]
            pub goal: crate::api::EndPoint,
            /// A single obstacle: the one-element form of `obstacles`. Give one form
            /// or the other; a request with both is refused (422 naming `/obstacle`).
            /// Errors about it are named `/obstacle/...`.
            #[serde(
                default,
                deserialize_with = "crate::api::object_only::opt_object",
                skip_serializing_if = "Option::is_none"
            )]
            pub obstacle: Option<crate::api::ObstacleDto>,
            /// The scene's obstacles: up to 16, in the client's order, which every
            /// answer keeps (`metrics.obstacle_clearances_m` has one entry per
            /// obstacle, in this order; errors name an entry as `/obstacles/3/...`).
            /// The reward's obstacle term adds up over all of them. Left out, `null`
            /// or `[]`: no obstacles. The policy planner takes only as many obstacles
            /// of danger above 0 as its model declares (`max_obstacles` in
            /// `GET /v1/models`); the optimiser takes any number.
            #[serde(
                default,
                deserialize_with = "crate::api::object_only::opt_objects",
                skip_serializing_if = "Option::is_none"
            )]
            #[schema(max_items = 16)]
            pub obstacles: Option<Vec<crate::api::ObstacleDto>>,
            /// Clock seconds at which the walker leaves the start, in `[0, 86 400]`
            /// (default 0). Every `t` of the answer is clock time counted from it, and
            /// a moving obstacle is scored where it is at each sample's clock time.
            /// Without moving obstacles it changes nothing but the `t` values.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            #[schema(minimum = 0.0, maximum = 86400.0, example = 0.0)]
            pub depart_s: Option<f64>,
            #[serde(
                default,
                deserialize_with = "crate::api::object_only::opt_object",
                skip_serializing_if = "Option::is_none"
            )]
            pub personality: Option<crate::api::PersonalityDto>,
            $($(#[$field_meta])* pub $field: $ty,)*
        }

        impl $name {
            /// The scene part of this request, borrowed.
            pub(crate) fn scene_part(&self) -> crate::api::scene::ScenePart<'_> {
                crate::api::scene::ScenePart {
                    frame: self.frame.as_ref(),
                    start: &self.start,
                    goal: &self.goal,
                    obstacle: self.obstacle.as_ref(),
                    obstacles: self.obstacles.as_deref(),
                    personality: self.personality.as_ref(),
                    depart_s: self.depart_s,
                }
            }
        }
    };
}
pub(super) use scene_request;

/// The scene part of a request (the fields [`scene_request!`] writes),
/// borrowed: what a plan and an evaluation are parsed from alike.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ScenePart<'a> {
    pub frame: Option<&'a FrameDto>,
    pub start: &'a EndPoint,
    pub goal: &'a EndPoint,
    pub obstacle: Option<&'a ObstacleDto>,
    pub obstacles: Option<&'a [ObstacleDto]>,
    pub personality: Option<&'a PersonalityDto>,
    pub depart_s: Option<f64>,
}
