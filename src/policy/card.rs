//! The model card (docs/model.md §9): the JSON file `models/<id>.json` beside each
//! `models/<id>.onnx`, saying what the network reads and returns, which
//! personalities it was trained for, how it was trained, and the sha256 of
//! the ONNX file. Served as is at `GET /v1/models`.
//!
//! The trainer fills the card; the runtime refuses a model whose card is
//! missing, whose hash differs, or whose observation it does not understand
//! ([`ModelCard::check_observation`]).
//!
//! The names of the graph's input and output ([`INPUT_NAME`],
//! [`OUTPUT_NAME`], [`BATCH_DIM`]) are part of the card's contract: the
//! exporter (`policy::onnx`) writes them, the runtime asks for them.

use std::path::Path;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::observation::{Layout, OBS_DIM, OBS_SLOTS, OBS_VERSION, WeightRanges, obs_layout};
use crate::path::FREE_NODES;

/// Name of the graph's only input, `float32[batch, D]` (the card's
/// [`ObservationSpec`]).
pub const INPUT_NAME: &str = "obs";
/// Name of the graph's only output, `float32[batch, 10]`, node positions in metres
/// (the card's [`ActionSpec`]; `float32[batch, K, 10]` for `K` candidates).
pub const OUTPUT_NAME: &str = "action";
/// Name of the symbolic batch dimension.
pub const BATCH_DIM: &str = "batch";

/// The card of one policy model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ModelCard {
    /// The model's id: the file stem of `<id>.onnx` and `<id>.json`.
    pub id: String,
    /// Lower-case hex sha256 of the ONNX file's bytes.
    pub onnx_sha256: String,
    pub observation: ObservationSpec,
    pub action: ActionSpec,
    /// The most obstacles that can change the reward (danger > 0, obstacle
    /// weight > 0) that the model takes in one query; a query with more is
    /// refused (422, pointing at the optimiser). Others are not counted.
    /// At most the observation's slots (4), unless `obstacle_windows`.
    pub max_obstacles: usize,
    /// Whether a query with more counting obstacles than the observation's
    /// slots is planned through windows: each run of that many consecutive
    /// slots (along the corridor) is planned as a query of its own, and the
    /// whole scene's exact reward chooses among their answers and repairs
    /// the best against every obstacle. `max_obstacles` may then exceed the
    /// slots, up to the 16 obstacles a scene holds.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub obstacle_windows: bool,
    /// Whether the model's network reads obstacles' velocities. A model
    /// without it answers a query with a moving obstacle that can change
    /// the reward by a 422 naming that obstacle's `velocity` and pointing at
    /// `"planner": "optimizer"`.
    #[serde(default)]
    pub moving_obstacles: bool,
    /// The ranges of the weight ratios `ρ_i` the model was trained for
    /// (see `policy::observation`); requests outside them are refused (422).
    pub weight_ranges: WeightRanges,
    pub training: TrainingInfo,
    /// Mean episode reward `R` of the final evaluation (in the units of a
    /// plan's `reward.total`);
    /// `null` for an untrained model (e.g. a test fixture).
    pub final_mean_reward: Option<f64>,
    pub reward_curve: RewardCurve,
    /// Version of the trainer that wrote the model (e.g. `pedplan 0.1.0`).
    pub trainer_version: String,
    /// Who or what made the model (a command line, a person, a CI job).
    pub created_by: String,
}

/// The graph's input: which observation layout, how wide, and its entries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ObservationSpec {
    /// Observation layout version, e.g. `pedplan-obs-v1`.
    pub version: String,
    /// Width `D` of `obs: float32[N, D]`.
    pub dim: usize,
    /// Names of the `D` entries, in order.
    pub layout: Vec<String>,
}

impl ObservationSpec {
    /// The layout this build writes and reads.
    pub fn current() -> Self {
        Self {
            version: OBS_VERSION.into(),
            dim: OBS_DIM,
            layout: obs_layout(),
        }
    }
}

/// The graph's output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ActionSpec {
    /// Output tensor name (`action`).
    pub name: String,
    /// Width of `action: float32[N, 10]` (or of each candidate).
    pub dim: usize,
    /// `K`: candidate paths per query. With `K > 1` the output is
    /// `float32[N, K, 10]` and the server answers the candidate with the best
    /// exact reward (the first of equals).
    #[serde(default = "one")]
    pub candidates: usize,
    /// Whether the server also scores repairs of the best candidate: the
    /// path pushed sideways until it is 1 cm outside every obstacle it
    /// enters, and its nodes snapped just onto the walking side of the
    /// centre line and just inside the boundary lines. The best path by
    /// exact reward is answered, the candidate itself when no repair beats it.
    #[serde(default)]
    pub repair: bool,
    /// When set, a query none of whose obstacles that can change the reward
    /// moves is answered from the first `still_candidates` candidates alone
    /// (and their repairs): a model that carries a still-scene policy's
    /// candidates first (`pedplan train`'s `companion`) answers still scenes
    /// exactly as that policy does, and every candidate competes where
    /// something moves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub still_candidates: Option<usize>,
    /// What the numbers mean.
    pub description: String,
}

fn one() -> usize {
    1
}

impl Default for ActionSpec {
    fn default() -> Self {
        Self {
            name: OUTPUT_NAME.into(),
            dim: FREE_NODES,
            candidates: 1,
            repair: false,
            still_candidates: None,
            description: "deterministic action: x (metres, corridor frame, keep-left) of the free \
                          nodes P_1..P_10 at y = -10, -8, ..., 8, clipped to [-5, 5]; keep-right \
                          queries are mirrored x -> -x before and after"
                .into(),
        }
    }
}

/// The OpenAPI schema `TrainingConfig`: the trainer's configuration as it
/// wrote it, a free-form object (`train::PpoConfig`, as in the model card).
pub struct TrainingConfig;

impl utoipa::PartialSchema for TrainingConfig {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder, Type};
        ObjectBuilder::new()
            .schema_type(Type::Object)
            .description(Some(
                "The training configuration as the trainer wrote it: a free-form object (`PpoConfig`: steps, learning rate, scene mix, …).",
            ))
            .additional_properties(Some(AdditionalProperties::FreeForm(true)))
            .into()
    }
}

impl utoipa::ToSchema for TrainingConfig {}

/// How the model was trained (filled by the trainer).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TrainingInfo {
    /// The training configuration as the trainer wrote it (free-form).
    #[schema(value_type = TrainingConfig)]
    pub config: serde_json::Value,
    /// Seed of the training run.
    pub seed: u64,
    /// Environment steps trained.
    pub steps: u64,
    /// Wall-clock training time in seconds.
    pub wall_time_s: f64,
}

/// The training reward curve: a CSV file beside the model and/or the points.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RewardCurve {
    /// File name of the CSV, relative to the card's folder (e.g. `default.rewards.csv`).
    #[serde(default)]
    pub file: Option<String>,
    /// (step, mean reward) points, possibly thinned.
    #[serde(default)]
    pub points: Vec<RewardPoint>,
}

/// One point of the reward curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RewardPoint {
    pub step: u64,
    pub mean_reward: f64,
}

impl ModelCard {
    /// A card for a new model with the current observation layout and action;
    /// `id` and `onnx_sha256` are filled in by `onnx::write_model`, the
    /// reward fields by the trainer.
    pub fn new(weight_ranges: WeightRanges, training: TrainingInfo) -> Self {
        Self {
            id: String::new(),
            onnx_sha256: String::new(),
            observation: ObservationSpec::current(),
            action: ActionSpec::default(),
            max_obstacles: OBS_SLOTS,
            obstacle_windows: false,
            moving_obstacles: false,
            weight_ranges,
            training,
            final_mean_reward: None,
            reward_curve: RewardCurve::default(),
            trainer_version: format!("pedplan {}", env!("CARGO_PKG_VERSION")),
            created_by: String::new(),
        }
    }

    /// Reads a card; the error says what is wrong with the file.
    pub fn read(path: &Path) -> Result<Self, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
        let de = &mut serde_json::Deserializer::from_slice(&bytes);
        serde_path_to_error::deserialize(de)
            .map_err(|e| format!("not a valid model card at {}: {}", e.path(), e.inner()))
    }

    /// The observation layout of the model, if this build reads it.
    pub fn layout(&self) -> Option<Layout> {
        Layout::from_version(&self.observation.version)
    }

    /// Whether this build can feed the model: an observation version it
    /// reads (its own or v3) with that version's width and layout, an action
    /// of 10, sane weight ranges, and motion only where the layout reads it.
    pub fn check_observation(&self) -> Result<(), String> {
        let Some(layout) = self.layout() else {
            return Err(format!(
                "observation version {:?} is unknown to this build, which reads {:?} and {:?}; retrain the model or use a matching pedplan",
                self.observation.version,
                OBS_VERSION,
                super::observation::v3::VERSION
            ));
        };
        let version = layout.version();
        if self.observation.dim != layout.dim() {
            return Err(format!(
                "observation dim {} does not match {} of {version}",
                self.observation.dim,
                layout.dim()
            ));
        }
        if self.observation.layout != layout.names() {
            return Err(format!(
                "observation layout differs from this build's {version}: {:?}",
                self.observation.layout
            ));
        }
        if self.moving_obstacles && !layout.reads_motion() {
            return Err(format!(
                "moving_obstacles is true, but {version} does not read obstacles' motion"
            ));
        }
        if self.action.dim != FREE_NODES {
            return Err(format!(
                "action dim {} is not {FREE_NODES}",
                self.action.dim
            ));
        }
        if !(1..=64).contains(&self.action.candidates) {
            return Err(format!(
                "action.candidates must lie in 1..=64; got {}",
                self.action.candidates
            ));
        }
        if let Some(m) = self.action.still_candidates
            && !(1..=self.action.candidates).contains(&m)
        {
            return Err(format!(
                "action.still_candidates must lie in 1..={} (the candidates); got {m}",
                self.action.candidates
            ));
        }
        let most = if self.obstacle_windows {
            crate::scene::MAX_OBSTACLES
        } else {
            OBS_SLOTS
        };
        if self.max_obstacles > most {
            return Err(if self.obstacle_windows {
                format!(
                    "max_obstacles {} exceeds the {most} obstacles a scene holds",
                    self.max_obstacles
                )
            } else {
                format!(
                    "max_obstacles {} exceeds the {OBS_SLOTS} obstacle slots of {version} (set obstacle_windows to take more)",
                    self.max_obstacles
                )
            });
        }
        for (key, r) in crate::personality::COMPONENT_KEYS[1..]
            .iter()
            .zip(self.weight_ranges.as_array())
        {
            if !(r.min.is_finite() && r.max.is_finite() && 0.0 <= r.min && r.min <= r.max) {
                return Err(format!(
                    "weight_ranges.{key} must satisfy 0 <= min <= max; got {}..{}",
                    r.min, r.max
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::testing::fixture_card;

    #[test]
    fn a_card_survives_a_json_round_trip() {
        let mut card = fixture_card();
        card.reward_curve.points.push(RewardPoint {
            step: 10,
            mean_reward: -1.5,
        });
        let json = serde_json::to_string(&card).unwrap();
        let back: ModelCard = serde_json::from_str(&json).unwrap();
        assert_eq!(back, card);
        assert!(card.check_observation().is_ok());
    }

    #[test]
    fn an_unknown_observation_version_is_refused() {
        let mut card = fixture_card();
        card.observation.version = "pedplan-obs-v0".into();
        assert!(
            card.check_observation()
                .unwrap_err()
                .contains("pedplan-obs-v0")
        );
        let mut card = fixture_card();
        card.observation.dim = 15;
        assert!(card.check_observation().unwrap_err().contains("dim 15"));
        let mut card = fixture_card();
        card.weight_ranges.obstacle.min = 3.0;
        card.weight_ranges.obstacle.max = 2.0;
        assert!(card.check_observation().unwrap_err().contains("obstacle"));
    }

    #[test]
    fn a_v3_card_is_still_read_but_cannot_declare_motion() {
        use crate::policy::observation::v3;
        let mut card = fixture_card();
        card.observation = ObservationSpec {
            version: v3::VERSION.into(),
            dim: v3::DIM,
            layout: v3::layout(),
        };
        assert_eq!(card.layout(), Some(Layout::V3));
        assert!(card.check_observation().is_ok());
        card.moving_obstacles = true;
        assert!(
            card.check_observation()
                .unwrap_err()
                .contains("does not read obstacles' motion")
        );
        // v3's width with v4's name is refused.
        let mut card = fixture_card();
        card.observation.dim = v3::DIM;
        assert!(card.check_observation().unwrap_err().contains("dim 43"));
    }

    #[test]
    fn reading_a_broken_card_names_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.json");
        let mut v = serde_json::to_value(fixture_card()).unwrap();
        v["observation"]["dim"] = serde_json::json!("sixteen");
        std::fs::write(&path, v.to_string()).unwrap();
        let err = ModelCard::read(&path).unwrap_err();
        assert!(err.contains("observation.dim"), "{err}");
    }
}
