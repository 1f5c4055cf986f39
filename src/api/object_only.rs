//! Deserializers that accept only JSON objects where the API has objects.
//!
//! serde's derived `Deserialize` of a struct also accepts a JSON array of its
//! fields in order (`"weights": [0.1, null]`, `"start": [1, -12]`), which the
//! API does not document and which would silently bind values by position.
//! These reject anything but an object with "expected a JSON object", while
//! keeping `serde_path_to_error`'s pointer into the fields. A batch's list of
//! queries is read here too, refused at the first query beyond the limit.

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
pub fn objects<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Vec<T>, D::Error> {
    d.deserialize_seq(Objects::<T>(PhantomData))
}

std::thread_local! {
    /// Most queries a batch read on this thread may hold (see [`with_batch_limit`]).
    static BATCH_LIMIT: std::cell::Cell<usize> = const { std::cell::Cell::new(usize::MAX) };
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

/// Runs `parse` (e.g. `from_json_slice::<BatchRequest>`) with `limit` as the
/// most queries a batch may hold: the parser refuses the batch at the first
/// query beyond it, naming `/queries`, instead of building it whole first.
pub fn with_batch_limit<R>(limit: usize, parse: impl FnOnce() -> R) -> R {
    let before = BATCH_LIMIT.with(|l| l.replace(limit));
    let out = parse();
    BATCH_LIMIT.with(|l| l.set(before));
    out
}
