//! One affine CBF constraint ψ(u) = a·u + c ≥ 0 on the UAV's command, its closed-form
//! minimal correction (20)/(57), and the acceleration bound ‖u‖ ≤ a_uav,max.

use hawk_model::Vec3;

/// Below this ‖a‖² the command cannot move ψ: the constraint is left alone.
pub(crate) const A2_MIN: f64 = 1e-24;

/// ψ(u) = a·u + c ≥ 0, with a = L_g h^i and c everything that does not depend on u_i
/// (L_f h, the threat term, κh).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraint {
    /// The row a = L_g h^i that multiplies the UAV's command u_i.
    pub a: Vec3,
    /// The part of ψ that does not depend on u_i: L_f h, the threat term and κh.
    pub c: f64,
}

impl Constraint {
    /// ψ at command `u` ((20): ψ = ḣ(x, u) + κh).
    pub fn psi(&self, u: &Vec3) -> f64 {
        self.a.dot(u) + self.c
    }

    /// (20)/(57): u_safe = −aᵀ/(a aᵀ) · min(0, ψ(u)), the smallest correction of `u` that
    /// makes ψ ≥ 0 (the CBF-QP (18) without the input bound). Zero when `a` ≈ 0, since
    /// then no command can change ψ.
    pub fn correction(&self, u: &Vec3) -> Vec3 {
        let a2 = self.a.norm_squared();
        let psi = self.psi(u);
        if !(a2 > A2_MIN && psi < 0.0) {
            return Vec3::zeros();
        }
        if psi.is_finite() {
            -self.a * (psi / a2)
        } else {
            // ψ = −∞: an unboundedly large push along a; [`bound`] turns it into a_max·â.
            self.a * (1e300 / a2.sqrt())
        }
    }
}

/// Result of bounding a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounded {
    /// The bounded command (m/s², z-down), ‖u‖ ≤ a_max.
    pub u: Vec3,
    /// ‖u‖ had to be reduced to a_max.
    pub saturated: bool,
}

/// Enforces ‖u‖ ≤ a_max on the command `u`, keeping the constraint `keep` (the one with
/// priority) whenever the ball allows it.
///
/// The paper's proof drops the drift term, so (57)–(58) can exceed the bound; plain radial
/// scaling would then break the constraint even when a bounded command satisfies it. When
/// ‖u‖ > a_max we take the point of {‖u‖ ≤ a_max} ∩ {ψ ≥ 0} nearest to `u`: radial scaling
/// when that satisfies ψ ≥ 0, else the projection on the plane ψ = 0 when that is in the ball,
/// else the nearest point of the circle where that plane cuts the sphere;
/// when the intersection is empty, u = a_max·â, the bounded command with the largest ψ.
pub fn bound(u: &Vec3, keep: Option<&Constraint>, a_max: f64) -> Bounded {
    let a_max = if a_max.is_finite() {
        a_max.max(0.0)
    } else {
        0.0
    };
    let n = u.norm();
    if n <= a_max {
        return Bounded {
            u: *u,
            saturated: false,
        };
    }
    let radial = if n.is_finite() && n > 0.0 {
        u * (a_max / n)
    } else {
        Vec3::zeros()
    };
    let Some(k) = keep.filter(|k| k.a.norm_squared() > A2_MIN) else {
        return Bounded {
            u: radial,
            saturated: true,
        };
    };
    if k.psi(&radial) >= 0.0 {
        return Bounded {
            u: radial,
            saturated: true,
        };
    }
    let a2 = k.a.norm_squared();
    if n.is_finite() && k.psi(u) < 0.0 {
        let q = u - k.a * (k.psi(u) / a2);
        if q.norm() <= a_max {
            return Bounded {
                u: q,
                saturated: true,
            };
        }
    }
    Bounded {
        u: circle_nearest(u, k, a_max).unwrap_or_else(|| k.a / a2.sqrt() * a_max),
        saturated: true,
    }
}

/// The point of the circle {ψ = 0, ‖u‖ = a_max} nearest `u` (from the plane's point nearest
/// the origin when `u` is not finite); `None` when the plane misses the sphere. `k.a` must
/// not be ≈ 0.
pub(crate) fn circle_nearest(u: &Vec3, k: &Constraint, a_max: f64) -> Option<Vec3> {
    let a2 = k.a.norm_squared();
    // Plane ψ = 0: its point nearest the origin and the radius of its circle on the sphere.
    let centre = -k.a * (k.c / a2);
    let r2 = a_max * a_max - centre.norm_squared();
    if r2.is_nan() || r2 < 0.0 {
        return None;
    }
    let on_plane = if u.norm().is_finite() {
        u - k.a * (k.psi(u) / a2)
    } else {
        centre
    };
    let dir = on_plane - centre;
    let dir = if dir.norm() > 1e-12 * a_max.max(1.0) {
        dir.normalize()
    } else {
        any_perpendicular(&(k.a / a2.sqrt()))
    };
    Some(centre + dir * r2.sqrt())
}

/// A unit vector perpendicular to the unit vector `n` (deterministic).
fn any_perpendicular(n: &Vec3) -> Vec3 {
    let helper = if n.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    n.cross(&helper).normalize()
}
