//! The walker as a request gives it (a preset with overrides) and the
//! presets as `GET /v1/personalities` lists them, with their OpenAPI schemas.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::object_only;
use crate::components::PerComponent;
use crate::personality::{Preset, WalkingSide, Weights};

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
#[schema(as = Personality)]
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

/// One preset as served at `GET /v1/personalities`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(as = Preset)]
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
