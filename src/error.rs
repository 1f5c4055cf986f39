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

/// An RFC 9457 problem document: the one error shape of the API and the CLI.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, ToSchema)]
pub struct Problem {
    /// A URI reference naming the kind of problem.
    #[serde(rename = "type")]
    #[schema(example = "/problems/validation")]
    pub type_: String,
    #[schema(example = "Invalid request")]
    pub title: String,
    #[schema(example = 422)]
    pub status: u16,
    #[schema(example = "/obstacle/radius: must be between 0.5 and 2 (metres); got 3")]
    pub detail: String,
    /// Every field that is wrong (validation problems only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldErrorDto>,
}

/// A field error as it appears in a problem document.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, ToSchema)]
#[schema(as = FieldError)]
pub struct FieldErrorDto {
    #[schema(example = "/obstacle/radius")]
    pub pointer: String,
    #[schema(example = "must be between 0.5 and 2 (metres); got 3")]
    pub message: String,
}

impl Problem {
    /// A validation problem (422) listing every bad field.
    pub fn validation(e: &ValidationError) -> Self {
        Problem {
            type_: "/problems/validation".into(),
            title: "Invalid request".into(),
            status: 422,
            detail: e.to_string(),
            errors: e
                .errors
                .iter()
                .map(|f| FieldErrorDto {
                    pointer: f.pointer.clone(),
                    message: f.message.clone(),
                })
                .collect(),
        }
    }

    /// A JSON body that could not be read as the request type (400 when the
    /// body is not JSON at all, 422 when a field has the wrong type).
    pub fn bad_json(e: &JsonError) -> Self {
        match e {
            JsonError::Syntax(msg) => Problem {
                type_: "/problems/malformed-json".into(),
                title: "Malformed JSON".into(),
                status: 400,
                detail: format!("the body is not valid JSON: {msg}"),
                errors: vec![],
            },
            JsonError::Field(v) => {
                let mut p = Problem::validation(v);
                p.type_ = "/problems/invalid-field".into();
                p
            }
        }
    }

    /// Any other problem.
    pub fn other(status: u16, type_: &str, title: &str, detail: impl Into<String>) -> Self {
        Problem {
            type_: type_.into(),
            title: title.into(),
            status,
            detail: detail.into(),
            errors: vec![],
        }
    }
}

/// Why a JSON body could not be read.
#[derive(Debug, Clone, PartialEq)]
pub enum JsonError {
    /// Not JSON (or truncated).
    Syntax(String),
    /// JSON, but a field is missing, unknown, or of the wrong type or range.
    Field(ValidationError),
}
