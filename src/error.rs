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

/// Escapes one JSON-pointer segment (RFC 6901).
fn escape_pointer(s: &str) -> String {
    s.replace('~', "~0").replace('/', "~1")
}

/// The JSON pointer of a `serde_path_to_error` path.
fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut pointer = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => pointer.push_str(&format!("/{index}")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                pointer.push('/');
                pointer.push_str(&escape_pointer(key));
            }
            Segment::Unknown => {}
        }
    }
    pointer
}

/// Reads `bytes` (a JSON object) as a `T`, naming the field (as a JSON pointer) when a value
/// has the wrong type, is missing or unknown, or is a number too large for a
/// 64-bit float (`1e999`, which serde_json reports as a syntax error).
/// Shared by the CLI and the server.
pub fn from_json_slice<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, JsonError> {
    // Fast path: a plain parse. Tracking the path allocates for every key
    // read, so it runs only to name the field of a document that failed (the
    // parse is deterministic, so it fails at the same place).
    let mut plain = serde_json::Deserializer::from_slice(bytes);
    let seed = crate::api::object_only::Object::<T>(std::marker::PhantomData);
    if let Ok(v) = serde::de::DeserializeSeed::deserialize(seed, &mut plain)
        && plain.end().is_ok()
    {
        return Ok(v);
    }
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let mut track = serde_path_to_error::Track::new();
    let seed = crate::api::object_only::Object::<T>(std::marker::PhantomData);
    let result = serde::de::DeserializeSeed::deserialize(
        seed,
        serde_path_to_error::Deserializer::new(&mut de, &mut track),
    )
    .map_err(|e| serde_path_to_error::Error::new(track.path(), e));
    match result {
        Ok(v) => {
            // Trailing characters after the document.
            de.end().map_err(|_| {
                JsonError::Syntax("trailing characters after the JSON document".into())
            })?;
            Ok(v)
        }
        Err(e) => {
            let mut pointer = pointer_of(e.path());
            let inner = e.inner();
            let msg = inner.to_string();
            let out_of_range = msg.starts_with("number out of range");
            use serde_json::error::Category;
            match inner.classify() {
                Category::Syntax | Category::Eof | Category::Io if !out_of_range => {
                    Err(JsonError::Syntax(msg))
                }
                _ => {
                    let msg = match msg.rfind(" at line ") {
                        Some(i) => msg[..i].to_string(),
                        None => msg,
                    };
                    // serde reports a missing field at the enclosing object.
                    if let Some(field) = msg
                        .strip_prefix("missing field `")
                        .and_then(|rest| rest.split('`').next())
                    {
                        pointer.push('/');
                        pointer.push_str(&escape_pointer(field));
                    }
                    let hint = if out_of_range {
                        " (numbers must be finite and fit in a 64-bit float)"
                    } else {
                        ""
                    };
                    Err(JsonError::Field(ValidationError::single(
                        if pointer.is_empty() {
                            "/".to_string()
                        } else {
                            pointer
                        },
                        format!("{msg}{hint}"),
                    )))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::PlanRequest;

    #[test]
    fn a_wrong_type_names_the_field_as_a_pointer() {
        let e = from_json_slice::<PlanRequest>(br#"{"start":{"x":"left"},"goal":{"x":0}}"#)
            .unwrap_err();
        let JsonError::Field(v) = e else {
            panic!("{e:?}")
        };
        assert_eq!(v.errors[0].pointer, "/start/x");
    }

    #[test]
    fn an_overflowing_number_names_the_field() {
        let e =
            from_json_slice::<PlanRequest>(br#"{"start":{"x":1e999},"goal":{"x":0}}"#).unwrap_err();
        let JsonError::Field(v) = e else {
            panic!("{e:?}")
        };
        assert_eq!(v.errors[0].pointer, "/start/x");
        assert!(v.errors[0].message.contains("finite"), "{v:?}");
    }

    #[test]
    fn unknown_fields_deep_in_a_batch_name_the_query_and_the_field() {
        let e = from_json_slice::<crate::api::BatchRequest>(
            br#"{"queries":[{"start":{"x":0},"goal":{"x":0}},{"start":{"x":0},"goal":{"x":0,"z":1}}]}"#,
        )
        .unwrap_err();
        let JsonError::Field(v) = e else {
            panic!("{e:?}")
        };
        assert_eq!(v.errors[0].pointer, "/queries/1/goal/z");
    }

    #[test]
    fn a_missing_field_and_garbage_are_told_apart() {
        let e = from_json_slice::<PlanRequest>(br#"{"start":{"x":0}}"#).unwrap_err();
        let JsonError::Field(v) = e else {
            panic!("{e:?}")
        };
        assert_eq!(v.errors[0].pointer, "/goal");
        for garbage in [
            &b"{\"start\":"[..],
            b"",
            b"NaN",
            br#"{"start":{"x":0},"goal":{"x":0}} x"#,
        ] {
            let e = from_json_slice::<PlanRequest>(garbage).unwrap_err();
            assert!(matches!(e, JsonError::Syntax(_)), "{e:?}");
        }
    }
}
