//! Personalities: the reward weights `κ1..κ6`, the bias `b` and the walking
//! side (docs/model.md §6), with the named presets users pick from.
//!
//! Only the *ratios* of the weights decide which path is best (scaling every
//! `κ` by one factor, or shifting `b`, never changes the optimum), which is what
//! lets one trained policy serve every personality inside its declared ranges.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::{KnownFormat, ObjectBuilder, Schema, SchemaFormat, Type};
use utoipa::{PartialSchema, ToSchema};

pub use crate::components::COMPONENT_KEYS;
use crate::components::{PerComponent, object_schema};
use crate::error::ValidationError;

/// The six reward weights `κ1..κ6`, keyed as in the API.
pub type Weights = PerComponent<f64>;

impl Weights {
    /// The authors' published weights, mapped onto docs/model.md §4.
    pub const DEFAULT: Weights = Weights {
        shortest_path: 0.004,
        direction_change: 0.03,
        parallel: 0.01,
        walking_side: 0.002,
        boundary: 0.0005,
        obstacle: 0.1,
    };

    /// What each weight multiplies, as the API documents it.
    const DOCS: PerComponent<&'static str> = PerComponent {
        shortest_path: "κ1, on R1 (shortest path, including the bias).",
        direction_change: "κ2, on R2 (direction changes over 30°).",
        parallel: "κ3, on R3 (lateral movement).",
        walking_side: "κ4, on R4 (samples on the wrong side).",
        boundary: "κ5, on R5 (samples within 0.5 m of a wall).",
        obstacle: "κ6, on R6 (obstacle).",
    };

    /// Every weight multiplied by `factor` (the optimum does not move).
    pub fn scaled(&self, factor: f64) -> Self {
        self.map(|w| w * factor)
    }
}

/// The `Weights` schema of the OpenAPI document: six required numbers, each
/// with what it weighs.
impl PartialSchema for Weights {
    fn schema() -> RefOr<Schema> {
        let number = |doc: &str| {
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
                .description(Some(doc))
                .into()
        };
        object_schema(
            "The six reward weights, keyed as in the API.",
            Weights::DOCS.map(number),
        )
    }
}

impl ToSchema for Weights {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("Weights")
    }
}

/// Which half of the corridor the walker prefers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema, Default)]
#[serde(rename_all = "lowercase")]
pub enum WalkingSide {
    /// Keep left: samples at `x ≥ 0` are penalised.
    #[default]
    Left,
    /// Keep right: samples at `x ≤ 0` are penalised.
    Right,
}

impl WalkingSide {
    pub fn opposite(self) -> Self {
        match self {
            WalkingSide::Left => WalkingSide::Right,
            WalkingSide::Right => WalkingSide::Left,
        }
    }
}

/// A complete personality: what the six reward components are weighted by.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Personality {
    pub weights: Weights,
    /// The bias `b` inside R1 (multiplied by κ1); it only shifts the reward.
    pub bias: f64,
    pub walking_side: WalkingSide,
}

impl Default for Personality {
    fn default() -> Self {
        Preset::Default.personality()
    }
}

impl Personality {
    /// Validates weights (finite, ≥ 0) and bias (finite). Pointers are those
    /// of the API request (`/personality/...`).
    pub fn new(
        weights: Weights,
        bias: f64,
        walking_side: WalkingSide,
    ) -> Result<Self, ValidationError> {
        let mut e = ValidationError::new();
        for (key, &w) in weights.iter() {
            if !w.is_finite() || w < 0.0 {
                e.push(
                    format!("/personality/weights/{key}"),
                    format!("must be a finite number ≥ 0; got {w}"),
                );
            } else if w > 1e6 {
                e.push(
                    format!("/personality/weights/{key}"),
                    format!("must be at most 1e6 (only ratios of weights matter; scale them all down); got {w}"),
                );
            }
        }
        if !bias.is_finite() || bias.abs() > 1e9 {
            e.push(
                "/personality/bias",
                format!("must be a finite number of magnitude ≤ 1e9; got {bias}"),
            );
        }
        e.into_result(Personality {
            weights,
            bias,
            walking_side,
        })
    }

    /// The same personality with the other walking side (used with mirroring).
    pub fn with_side(&self, walking_side: WalkingSide) -> Self {
        Personality {
            walking_side,
            ..*self
        }
    }
}

/// The walking speed of a personality that names none, m/s (the SFM's `v0`).
pub const DEFAULT_SPEED_MPS: f64 = 1.34;
/// The fastest walking speed a personality may have, m/s.
pub const MAX_SPEED_MPS: f64 = 3.0;
/// The slowest walking speed a personality may have, m/s: 1 cm/s. The
/// contract's range is `(0, 3]`; a speed just above zero (say `5e-324`) would
/// make every time along the path infinite, which JSON cannot carry.
pub const MIN_SPEED_MPS: f64 = 0.01;

/// Validates a walking speed: in `[0.01, 3]` m/s. The pointer is the request's.
pub fn check_speed(speed_mps: f64) -> Result<f64, ValidationError> {
    if speed_mps.is_finite() && (MIN_SPEED_MPS..=MAX_SPEED_MPS).contains(&speed_mps) {
        Ok(speed_mps)
    } else {
        Err(ValidationError::single(
            "/personality/speed_mps",
            format!(
                "must be a walking speed in [{MIN_SPEED_MPS}, {MAX_SPEED_MPS}] metres per second; got {speed_mps}"
            ),
        ))
    }
}

/// The named presets served at `GET /v1/personalities`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The authors' published weights (docs/model.md §6), keep-left.
    Default,
    /// Follows the rules: 3× walking-side and 3× boundary weight.
    LawAbiding,
    /// Wary of danger and of walls: 3× obstacle and 3× boundary weight.
    Cautious,
    /// In a rush: 2× shortest-path weight, half the side, smoothness and
    /// parallel weights.
    Hurried,
    /// The default weights for right-hand-traffic places: keep right.
    KeepRight,
}

impl Preset {
    pub const ALL: [Preset; 5] = [
        Preset::Default,
        Preset::LawAbiding,
        Preset::Cautious,
        Preset::Hurried,
        Preset::KeepRight,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Preset::Default => "default",
            Preset::LawAbiding => "law_abiding",
            Preset::Cautious => "cautious",
            Preset::Hurried => "hurried",
            Preset::KeepRight => "keep_right",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    pub fn description(self) -> &'static str {
        match self {
            Preset::Default => "The authors' published weights, keeping left.",
            Preset::LawAbiding => {
                "Keeps to its side and away from walls: 3x walking_side and 3x boundary."
            }
            Preset::Cautious => "Gives danger and walls a wide berth: 3x obstacle and 3x boundary.",
            Preset::Hurried => {
                "Takes the short way: 2x shortest_path; half direction_change, parallel and walking_side."
            }
            Preset::KeepRight => "The default weights, keeping right (right-hand-traffic places).",
        }
    }

    /// The preset's walking speed, m/s. It turns path lengths into times
    /// (docs/model.md §10) and never enters the reward: a hurried walker is faster
    /// than the default 1.34 m/s, a cautious or rule-keeping one slower.
    pub fn speed_mps(self) -> f64 {
        match self {
            Preset::Default | Preset::KeepRight => DEFAULT_SPEED_MPS,
            Preset::LawAbiding => 1.3,
            Preset::Cautious => 1.15,
            Preset::Hurried => 1.6,
        }
    }

    pub fn personality(self) -> Personality {
        let d = Weights::DEFAULT;
        let (weights, walking_side) = match self {
            Preset::Default => (d, WalkingSide::Left),
            Preset::LawAbiding => (
                Weights {
                    walking_side: 3.0 * d.walking_side,
                    boundary: 3.0 * d.boundary,
                    ..d
                },
                WalkingSide::Left,
            ),
            Preset::Cautious => (
                Weights {
                    obstacle: 3.0 * d.obstacle,
                    boundary: 3.0 * d.boundary,
                    ..d
                },
                WalkingSide::Left,
            ),
            Preset::Hurried => (
                Weights {
                    shortest_path: 2.0 * d.shortest_path,
                    direction_change: 0.5 * d.direction_change,
                    parallel: 0.5 * d.parallel,
                    walking_side: 0.5 * d.walking_side,
                    ..d
                },
                WalkingSide::Left,
            ),
            Preset::KeepRight => (d, WalkingSide::Right),
        };
        Personality {
            weights,
            bias: 40.0,
            walking_side,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_preset_is_the_authors_weights() {
        let p = Preset::Default.personality();
        assert_eq!(
            p.weights.as_array(),
            [0.004, 0.03, 0.01, 0.002, 0.0005, 0.1]
        );
        assert_eq!(p.bias, 40.0);
        assert_eq!(p.walking_side, WalkingSide::Left);
    }

    #[test]
    fn a_hurried_walker_is_faster_and_a_cautious_one_slower_than_the_default() {
        assert!(Preset::Hurried.speed_mps() > Preset::Default.speed_mps());
        assert!(Preset::Cautious.speed_mps() < Preset::Default.speed_mps());
        for p in Preset::ALL {
            assert_eq!(check_speed(p.speed_mps()), Ok(p.speed_mps()));
        }
        for bad in [0.0, -1.0, 3.01, f64::NAN] {
            assert!(check_speed(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn preset_names_round_trip() {
        for p in Preset::ALL {
            assert_eq!(Preset::from_name(p.name()), Some(p));
        }
        assert_eq!(Preset::from_name("reckless"), None);
    }

    #[test]
    fn negative_weights_and_infinite_bias_are_rejected() {
        let w = Weights {
            obstacle: -1.0,
            ..Weights::DEFAULT
        };
        let err = Personality::new(w, f64::INFINITY, WalkingSide::Left).unwrap_err();
        let pointers: Vec<_> = err.errors.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(
            pointers,
            ["/personality/weights/obstacle", "/personality/bias"]
        );
    }
}
