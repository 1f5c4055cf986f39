//! Parsing the walker of a request: the preset with its overrides into a
//! validated [`Personality`], and the walking speed.

use crate::api::personality::PersonalityDto;
use crate::error::ValidationError;
use crate::personality::{Personality, Preset, check_speed};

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
pub(super) fn parse_walker(
    dto: Option<&PersonalityDto>,
) -> Result<(Personality, f64), ValidationError> {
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
