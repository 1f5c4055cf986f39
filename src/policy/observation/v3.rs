//! The observation layout `pedplan-obs-v3`, still read so that models trained
//! for it keep serving: the start and goal, four slots of nine features, the
//! five weight ratios (43 numbers). It knows no motion, so a v3 model's card
//! never declares `moving_obstacles` and the server refuses it every query
//! with a counting moving obstacle (`policy::runtime::check_motion`);
//! the obstacles it sees stand still and are slotted by centre `y`, then `x`.

use super::{SLOT_BASE, obstacle_gate, straight_x};
use crate::scene::{Obstacle, Scene, WALL_X_M};

/// Its version string.
pub const VERSION: &str = "pedplan-obs-v3";
/// Features per obstacle slot.
pub const SLOT_DIM: usize = 9;
/// Where the five weight ratios begin.
const RHO_BASE: usize = SLOT_BASE + super::OBS_SLOTS * SLOT_DIM;
/// Its width.
pub const DIM: usize = RHO_BASE + 5;
/// Names of one slot's features (`g` the slot's gate).
const SLOT_LAYOUT: [&str; SLOT_DIM] = [
    "g",
    "g * obstacle_x/5",
    "g * (obstacle_y+1)/11",
    "g * (radius-1.25)/0.75",
    "g * danger",
    "e^2 = rho_obstacle * danger^2",
    "g * (obstacle_x - straight_line_x(obstacle_y))/5",
    "g * (gap_left_of_obstacle_m)/10",
    "g * (gap_right_of_obstacle_m)/10",
];

/// Names of its entries, in order (as v3 cards list them).
pub fn layout() -> Vec<String> {
    super::layout_of(&SLOT_LAYOUT)
}

/// One obstacle's slot.
fn slot_features(scene: &Scene, ob: &Obstacle, rho_obstacle: f64) -> [f64; SLOT_DIM] {
    let g = obstacle_gate(ob.danger, rho_obstacle);
    let c = ob.center;
    [
        g,
        g * c.x / WALL_X_M,
        g * (c.y + 1.0) / 11.0,
        g * (ob.radius_m - 1.25) / 0.75,
        g * ob.danger,
        rho_obstacle * ob.danger * ob.danger,
        g * (c.x - straight_x(scene, c.y)) / WALL_X_M,
        g * (c.x - ob.radius_m + WALL_X_M) / 10.0,
        g * (WALL_X_M - c.x - ob.radius_m) / 10.0,
    ]
}

/// The v3 observation of a keep-left scene with weight ratios `rho`, in the
/// first [`DIM`] entries of `out` (the rest are left as they are).
pub fn observe_into(scene: &Scene, rho: &[f64; 5], out: &mut [f32]) {
    let mut o = [0f64; DIM];
    o[0] = scene.start().x / WALL_X_M;
    o[1] = scene.goal().x / WALL_X_M;
    let (list, n) = crate::reward::counting_obstacle_array(scene, rho[4]);
    let mut slots = list;
    // A stable sort keeps the client's order among equal (y, x).
    slots[..n].sort_by(|a, b| {
        a.center
            .y
            .total_cmp(&b.center.y)
            .then(a.center.x.total_cmp(&b.center.x))
    });
    for (slot, ob) in slots[..n.min(super::OBS_SLOTS)].iter().enumerate() {
        let b = SLOT_BASE + slot * SLOT_DIM;
        o[b..b + SLOT_DIM].copy_from_slice(&slot_features(scene, ob, rho[4]));
    }
    for i in 0..5 {
        o[RHO_BASE + i] = rho[i] / 2.0;
    }
    for (to, from) in out[..DIM].iter_mut().zip(o) {
        *to = from as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_still_obstacle_fills_the_first_nine_features_of_its_v4_slot() {
        // v4 sees a still obstacle at its centre: its first nine features are
        // v3's, and v4's motion features are zero.
        let o = Obstacle::new(2.0, -3.0, 1.2, 0.7).unwrap();
        let scene = Scene::new(-1.0, 2.0, &[o]).unwrap();
        let rho = [1.0, 0.5, 2.0, 1.0, 1.5];
        let mut v3 = [0f32; DIM];
        observe_into(&scene, &rho, &mut v3);
        let v4 = super::super::observe(&scene, &rho);
        assert_eq!(v3[..SLOT_BASE + SLOT_DIM], v4[..SLOT_BASE + SLOT_DIM]);
        assert_eq!(v3[RHO_BASE..], v4[super::super::OBS_DIM - 5..]);
        assert_eq!(layout().len(), DIM);
    }
}
