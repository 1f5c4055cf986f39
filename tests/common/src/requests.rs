//! Request bodies that several suites send.

use serde_json::Value;

/// A 12-point path from ten node positions.
pub fn path_json(start_x: f64, nodes: [f64; 10], goal_x: f64) -> Value {
    let mut pts = vec![serde_json::json!({"x": start_x, "y": -12.0})];
    for (k, x) in nodes.iter().enumerate() {
        pts.push(serde_json::json!({"x": x, "y": -10.0 + 2.0 * k as f64}));
    }
    pts.push(serde_json::json!({"x": goal_x, "y": 10.0}));
    Value::Array(pts)
}
