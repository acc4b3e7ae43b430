//! The reward (docs/SEMANTICS.md §5).
//!
//! ```text
//! r = -( |v - v_lead| + 3·DE(d) + 0.1·|jerk| + 0.05·|a| )
//! ```
//!
//! This is the paper's formula: the paper's script overwrote the collision penalty (100 for
//! `d <= 0`) with `3·|5 - d|`; here the penalty stands.

/// Lower edge of the safe following zone (m).
pub const SAFE_MIN: f32 = 5.0;
/// Upper edge of the safe following zone (m).
pub const SAFE_MAX: f32 = 30.0;
/// Distance error of a collision (`d <= 0`).
pub const COLLISION_PENALTY: f32 = 100.0;

/// Weight of the distance error.
pub const W_DISTANCE: f32 = 3.0;
/// Weight of `|jerk|`.
pub const W_JERK: f32 = 0.1;
/// Weight of `|a|`.
pub const W_ACCEL: f32 = 0.05;

/// The distance error `DE(d)`: 100 at or below contact, `3·(5 - d)` too close, `d - 30` too
/// far, 0 inside the safe zone `[5, 30]` (both edges included).
#[inline]
pub fn distance_error(d: f32) -> f32 {
    if d <= 0.0 {
        COLLISION_PENALTY
    } else if d < SAFE_MIN {
        3.0 * (SAFE_MIN - d)
    } else if d > SAFE_MAX {
        d - SAFE_MAX
    } else {
        0.0
    }
}

/// Whether `d` lies in the safe zone `5 <= d <= 30`.
#[inline]
pub fn in_safe_zone(d: f32) -> bool {
    (SAFE_MIN..=SAFE_MAX).contains(&d)
}

/// The step reward for ego speed `v`, lead speed `v_lead`, gap `d`, `jerk` and acceleration `a`.
#[inline]
pub fn reward(v: f32, v_lead: f32, d: f32, jerk: f32, a: f32) -> f32 {
    -(libm::fabsf(v - v_lead) + W_DISTANCE * distance_error(d) + W_JERK * libm::fabsf(jerk) + W_ACCEL * libm::fabsf(a))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn below(x: f32) -> f32 {
        f32::from_bits(x.to_bits() - 1)
    }
    fn above(x: f32) -> f32 {
        f32::from_bits(x.to_bits() + 1)
    }

    #[test]
    fn distance_error_at_and_around_every_boundary() {
        // d = 0: collision, and either side.
        assert_eq!(distance_error(0.0), 100.0);
        assert_eq!(distance_error(-0.0), 100.0);
        assert_eq!(distance_error(-1e-6), 100.0);
        assert_eq!(distance_error(-50.0), 100.0);
        let just_above_zero = f32::from_bits(1); // smallest positive subnormal
        assert_eq!(distance_error(just_above_zero), 15.0);
        assert_eq!(distance_error(0.5), 13.5);
        // d = 5: closed lower edge of the safe zone.
        assert_eq!(distance_error(5.0), 0.0);
        assert_eq!(distance_error(below(5.0)), 3.0 * (5.0 - below(5.0)));
        assert!(distance_error(below(5.0)) > 0.0);
        assert_eq!(distance_error(above(5.0)), 0.0);
        assert_eq!(distance_error(4.0), 3.0);
        // d = 30: closed upper edge.
        assert_eq!(distance_error(30.0), 0.0);
        assert_eq!(distance_error(below(30.0)), 0.0);
        assert_eq!(distance_error(above(30.0)), above(30.0) - 30.0);
        assert!(distance_error(above(30.0)) > 0.0);
        assert_eq!(distance_error(31.0), 1.0);
        assert_eq!(distance_error(17.5), 0.0);
    }

    #[test]
    fn safe_zone_edges_are_closed() {
        assert!(in_safe_zone(5.0) && in_safe_zone(30.0) && in_safe_zone(17.5));
        assert!(!in_safe_zone(below(5.0)) && !in_safe_zone(above(30.0)));
        assert!(!in_safe_zone(f32::NAN));
    }

    #[test]
    fn reward_terms() {
        // perfect following inside the zone, no jerk, no acceleration
        assert_eq!(reward(10.0, 10.0, 17.5, 0.0, 0.0), 0.0);
        // each term on its own
        assert_eq!(reward(12.0, 10.0, 17.5, 0.0, 0.0), -2.0);
        assert_eq!(reward(10.0, 12.0, 17.5, 0.0, 0.0), -2.0);
        assert_eq!(reward(10.0, 10.0, 0.0, 0.0, 0.0), -300.0);
        assert_eq!(reward(10.0, 10.0, 4.0, 0.0, 0.0), -9.0);
        assert_eq!(reward(10.0, 10.0, 32.0, 0.0, 0.0), -6.0);
        assert_eq!(reward(10.0, 10.0, 17.5, -4.0, 0.0), -0.4);
        assert_eq!(reward(10.0, 10.0, 17.5, 0.0, -2.0), -0.1);
        // all together
        let r = reward(11.0, 10.0, 2.0, 1.0, 2.0);
        assert!((r - -(1.0 + 27.0 + 0.1 + 0.1)).abs() < 1e-5);
    }
}
