//! The inertial frame and vector helpers.
//!
//! Erratum (docs/errata.md, (1)): (1) has ż = −V sin γ and gravity acts as +g on z, so the
//! inertial frame is **z-down** (north-east-down style). Every position, velocity and
//! acceleration in hawk uses this one frame; altitude = −z.

/// 3D vector of the inertial z-down frame (SI units).
pub type Vec3 = nalgebra::Vector3<f64>;

/// Gravity acceleration g = 9.8 m/s² (Table 1 / eq. (1)).
pub const G: f64 = 9.8;

/// Plain array → vector (the wire and the CSV use plain `[f64; 3]`).
pub fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

/// Vector → plain array.
pub fn arr(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Altitude above the flat earth (z is down).
pub fn altitude(p: &Vec3) -> f64 {
    -p.z
}

/// Unit vector of `v`, or `None` when its norm is below `eps` (never a NaN).
pub fn unit_or_none(v: &Vec3, eps: f64) -> Option<Vec3> {
    let n = v.norm();
    if n.is_finite() && n > eps {
        Some(v / n)
    } else {
        None
    }
}
