//! Reading a request body: JSON bytes to a request type, with every failure
//! named by a JSON pointer (RFC 6901) to the field the client must fix.
//!
//! Shared by the CLI and the server, so both answer a bad body with the same
//! problem document.

use std::marker::PhantomData;

use super::object_only::Object;
use crate::error::{JsonError, ValidationError};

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
    let seed = Object::<T>(PhantomData);
    if let Ok(v) = serde::de::DeserializeSeed::deserialize(seed, &mut plain)
        && plain.end().is_ok()
    {
        return Ok(v);
    }
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let mut track = serde_path_to_error::Track::new();
    let seed = Object::<T>(PhantomData);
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
    use crate::api::{BatchRequest, PlanRequest};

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
        let e = from_json_slice::<BatchRequest>(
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
                let r: PlanRequest = from_json_slice(body.as_bytes()).unwrap();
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
}
