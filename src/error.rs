//! Validation errors shared by the planning core, the CLI and the HTTP API.
//!
//! Every check at the edge reports *which* field is wrong (as an RFC 6901 JSON
//! pointer into the request the user sent) and *what to do about it*, so the same
//! error can be printed by the CLI and returned as `application/problem+json` by
//! the server without translation.

use serde::Serialize;
use utoipa::ToSchema;

/// One problem with one field of a request.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FieldError {
    /// JSON pointer (RFC 6901) to the offending field, e.g. `/obstacle/radius`.
    #[schema(example = "/obstacle/radius")]
    pub pointer: String,
    /// What is wrong and how to fix it.
    #[schema(example = "must be between 0.5 and 2 (metres); got 3")]
    pub message: String,
}

/// A request that cannot be planned, with every field that is wrong.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ValidationError {
    pub errors: Vec<FieldError>,
}

impl ValidationError {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn single(pointer: impl Into<String>, message: impl Into<String>) -> Self {
        let mut e = Self::new();
        e.push(pointer, message);
        e
    }

    pub fn push(&mut self, pointer: impl Into<String>, message: impl Into<String>) {
        self.errors.push(FieldError {
            pointer: pointer.into(),
            message: message.into(),
        });
    }

    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// Moves every pointer under `prefix` (e.g. `/queries/3`), for errors found
    /// inside a batch item.
    pub fn prefixed(mut self, prefix: &str) -> Self {
        for e in &mut self.errors {
            e.pointer = format!("{prefix}{}", e.pointer);
        }
        self
    }

    pub fn extend(&mut self, other: ValidationError) {
        self.errors.extend(other.errors);
    }

    /// `Ok(v)` when nothing was recorded, otherwise the collected errors.
    pub fn into_result<T>(self, value: T) -> Result<T, ValidationError> {
        if self.is_empty() {
            Ok(value)
        } else {
            Err(self)
        }
    }
}

impl std::fmt::Display for ValidationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = self
            .errors
            .iter()
            .map(|e| format!("{}: {}", e.pointer, e.message))
            .collect();
        write!(f, "{}", parts.join("; "))
    }
}

impl std::error::Error for ValidationError {}

/// Checks that `value` is a finite number within `[lo, hi]`, recording an error
/// at `pointer` otherwise. `what` names the quantity and its unit for the message.
pub(crate) fn check_range(
    errors: &mut ValidationError,
    pointer: &str,
    value: f64,
    lo: f64,
    hi: f64,
    what: &str,
) {
    if !value.is_finite() {
        errors.push(pointer, format!("must be a finite number ({what})"));
    } else if value < lo || value > hi {
        errors.push(
            pointer,
            format!("must be between {lo} and {hi} ({what}); got {value}"),
        );
    }
}
