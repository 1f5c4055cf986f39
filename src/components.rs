//! One value per reward component: the six components `R1..R6` of
//! docs/model.md §4, named once, in that order.
//!
//! The weights `κ1..κ6`, a path's raw `R1..R6` and its breakdown each hold one
//! value per component. [`PerComponent`] spells the six names once (they are
//! the API's keys, the serde field names), so code reads `w.obstacle` rather
//! than an index, and a new component is added in one place. It sits at the
//! bottom of the house, below the personality and the reward that build on it.

use serde::{Deserialize, Serialize};
use utoipa::openapi::RefOr;
use utoipa::openapi::schema::{Object, ObjectBuilder, Schema, Type};

/// How many components the reward has.
pub const COMPONENT_COUNT: usize = 6;

/// One `T` per reward component, keyed as in the API and ordered as in
/// docs/model.md §4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct PerComponent<T> {
    /// R1, the shortest path (including the bias).
    pub shortest_path: T,
    /// R2, direction changes over 30°.
    pub direction_change: T,
    /// R3, lateral movement.
    pub parallel: T,
    /// R4, samples on the wrong side.
    pub walking_side: T,
    /// R5, samples within 0.5 m of a wall.
    pub boundary: T,
    /// R6, the obstacles.
    pub obstacle: T,
}

impl PerComponent<&'static str> {
    /// Each component's API key: its field name, as serde writes it.
    pub const KEYS: Self = PerComponent {
        shortest_path: "shortest_path",
        direction_change: "direction_change",
        parallel: "parallel",
        walking_side: "walking_side",
        boundary: "boundary",
        obstacle: "obstacle",
    };
}

/// The API keys of the components, in the order of docs/model.md §4.
pub const COMPONENT_KEYS: [&str; COMPONENT_COUNT] = PerComponent::KEYS.as_array();

impl<T> PerComponent<T> {
    /// The components in the order of docs/model.md §4.
    pub fn from_array(a: [T; COMPONENT_COUNT]) -> Self {
        let [
            shortest_path,
            direction_change,
            parallel,
            walking_side,
            boundary,
            obstacle,
        ] = a;
        PerComponent {
            shortest_path,
            direction_change,
            parallel,
            walking_side,
            boundary,
            obstacle,
        }
    }

    /// The components in the order of docs/model.md §4.
    pub fn into_array(self) -> [T; COMPONENT_COUNT] {
        let PerComponent {
            shortest_path,
            direction_change,
            parallel,
            walking_side,
            boundary,
            obstacle,
        } = self;
        [
            shortest_path,
            direction_change,
            parallel,
            walking_side,
            boundary,
            obstacle,
        ]
    }

    /// A copy of the components in the order of docs/model.md §4.
    pub const fn as_array(&self) -> [T; COMPONENT_COUNT]
    where
        T: Copy,
    {
        [
            self.shortest_path,
            self.direction_change,
            self.parallel,
            self.walking_side,
            self.boundary,
            self.obstacle,
        ]
    }

    /// `f` of each component's key, called in the order of docs/model.md §4.
    pub fn from_fn(f: impl FnMut(&'static str) -> T) -> Self {
        PerComponent::KEYS.map(f)
    }

    /// References to the components.
    pub fn as_ref(&self) -> PerComponent<&T> {
        PerComponent {
            shortest_path: &self.shortest_path,
            direction_change: &self.direction_change,
            parallel: &self.parallel,
            walking_side: &self.walking_side,
            boundary: &self.boundary,
            obstacle: &self.obstacle,
        }
    }

    /// `f` of each component, called in the order of docs/model.md §4.
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> PerComponent<U> {
        // A struct expression evaluates its fields in the order written.
        PerComponent {
            shortest_path: f(self.shortest_path),
            direction_change: f(self.direction_change),
            parallel: f(self.parallel),
            walking_side: f(self.walking_side),
            boundary: f(self.boundary),
            obstacle: f(self.obstacle),
        }
    }

    /// The pairs of the same component of `self` and `other`.
    pub fn zip<U>(self, other: PerComponent<U>) -> PerComponent<(T, U)> {
        PerComponent {
            shortest_path: (self.shortest_path, other.shortest_path),
            direction_change: (self.direction_change, other.direction_change),
            parallel: (self.parallel, other.parallel),
            walking_side: (self.walking_side, other.walking_side),
            boundary: (self.boundary, other.boundary),
            obstacle: (self.obstacle, other.obstacle),
        }
    }

    /// Each component with its API key, in the order of docs/model.md §4.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &T)> {
        COMPONENT_KEYS.into_iter().zip(self.as_ref().into_array())
    }

    /// The five components other than `shortest_path`, in order: the layout
    /// of the weight ratios `ρ_2..ρ_6`, which are taken relative to it.
    pub fn without_shortest_path(self) -> [T; COMPONENT_COUNT - 1] {
        let [_, rest @ ..] = self.into_array();
        rest
    }
}

impl PerComponent<f64> {
    /// `Σ_i self_i · other_i`, summed left to right in the order of
    /// docs/model.md §4 (the total reward's order: `Σ κ_i R_i`).
    #[inline]
    pub fn dot(&self, other: &PerComponent<f64>) -> f64 {
        self.shortest_path * other.shortest_path
            + self.direction_change * other.direction_change
            + self.parallel * other.parallel
            + self.walking_side * other.walking_side
            + self.boundary * other.boundary
            + self.obstacle * other.obstacle
    }
}

/// The OpenAPI object of a [`PerComponent`]: every key required, each with
/// the schema `property` gives it. Its properties are listed by key (as
/// utoipa lists a derived struct's), `required` in component order.
pub fn object_schema(description: &str, property: PerComponent<RefOr<Schema>>) -> RefOr<Schema> {
    let mut object = ObjectBuilder::new()
        .schema_type(Type::Object)
        .description(Some(description));
    for (key, schema) in COMPONENT_KEYS.into_iter().zip(property.into_array()) {
        object = object.property(key, schema).required(key);
    }
    let object: Object = object.build();
    RefOr::T(Schema::Object(object))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_keys_are_the_serde_field_names_in_order() {
        let json = serde_json::to_string(&PerComponent::from_array([0, 1, 2, 3, 4, 5])).unwrap();
        let mut expected = String::from("{");
        for (i, key) in COMPONENT_KEYS.iter().enumerate() {
            if i > 0 {
                expected.push(',');
            }
            expected.push_str(&format!("\"{key}\":{i}"));
        }
        expected.push('}');
        assert_eq!(json, expected);
        assert_eq!(PerComponent::from_fn(|k| k), PerComponent::KEYS);
    }

    #[test]
    fn map_zip_and_iter_keep_each_value_with_its_key() {
        let a = PerComponent::from_array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let b = a.map(|x| x * 10.0);
        assert_eq!(b.obstacle, 60.0);
        let pairs = a.zip(b);
        assert_eq!(pairs.parallel, (3.0, 30.0));
        let keyed: Vec<(&str, f64)> = b.iter().map(|(k, v)| (k, *v)).collect();
        assert_eq!(keyed[0], ("shortest_path", 10.0));
        assert_eq!(keyed[5], ("obstacle", 60.0));
        assert_eq!(a.without_shortest_path(), [2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(PerComponent::from_array(a.into_array()), a);
    }

    #[test]
    fn dot_sums_left_to_right_in_component_order() {
        let w = PerComponent::from_array([0.004, 0.03, 0.01, 0.002, 0.0005, 0.1]);
        let r = PerComponent::from_array([-4.2, -3.0, -1.5, -221.0, -0.0, 2.2]);
        let by_hand =
            0.004 * -4.2 + 0.03 * -3.0 + 0.01 * -1.5 + 0.002 * -221.0 + 0.0005 * -0.0 + 0.1 * 2.2;
        assert_eq!(w.dot(&r), by_hand);
    }
}
