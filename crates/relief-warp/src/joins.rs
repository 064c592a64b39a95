//! Which neighbouring texels belong to one surface: the rule that decides whether the warp
//! interpolates between two samples or leaves a tear.
//!
//! Two covered neighbours `p`, `q` one texel apart along an image axis are *joined* when
//!
//! * their depth step is small, `|s_q − s_p| ≤ tear` (a wall no steeper than
//!   [`WarpOptions::tear_slope`](crate::WarpOptions::tear_slope) texels per texel), or
//! * the step is steep but *both normals agree with it*. Take the slice of the surface along
//!   the step: the plane spanned by the step's image axis and the face normal. In it the
//!   chord `T` between the two surface points is one texel across and `Δs · extent` down, and
//!   each texel's normal projects to `m` (its component along the axis, and `nz`). Joined
//!   when, for both texels, `m` is a substantial part of the normal (`|m| ≥ 1/2`: the surface
//!   slopes along the step, it is not a wall parallel to it) and `T` is within
//!   `asin(join_sine)` of the slice's tangent, `|m · T| ≤ join_sine · |m| · |T|`.
//!
//! The second case is a continuous surface that this face sees nearly edge-on (the flank of a
//! body, the underside of a neck seen from below). A depth step alone cannot tell it from a
//! discontinuity, but the normals can: across a true discontinuity at least one side (the
//! surface behind) faces the face, so its slice tangent is far from the chord; and two walls
//! parallel to the step (the silhouettes of a head and of the body behind it, one texel
//! apart) are told apart by `|m|`. Without the second case such flanks are torn into
//! isolated splats and leave holes wherever the eye sees them more squarely than the face
//! does.

/// The join rule for one face (see the module docs). Depths in `[0, 1]` units of the box
/// extent, normals in the face's tangent frame (x right, y up, z out of the face).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Joins {
    /// Largest depth step joined without looking at the normals, along u and v.
    pub tear_u: f32,
    pub tear_v: f32,
    /// Box extent along the face normal in texel sizes along u and v: the chord of a step
    /// `Δs` along u is `(1, 0, −Δs·depth_u)` texels.
    pub depth_u: f32,
    pub depth_v: f32,
    /// Squared sine of the largest angle between a chord and a texel's tangent plane for a
    /// steep step to be joined; 0 turns the normal test off.
    pub sine2: f32,
}

impl Joins {
    /// `p` and `q` (`[nx, ny, nz, s]`, cleaned) adjacent along u (`q` right of `p`).
    #[inline(always)]
    pub fn along_u(&self, p: &[f32; 4], q: &[f32; 4]) -> bool {
        let ds = q[3] - p[3];
        ds.abs() <= self.tear_u || self.chord_fits([p[0], p[2]], [q[0], q[2]], [1.0, -ds * self.depth_u])
    }

    /// `p` and `q` adjacent along v (`q` below `p`: v grows downward, tangent y upward).
    #[inline(always)]
    pub fn along_v(&self, p: &[f32; 4], q: &[f32; 4]) -> bool {
        let ds = q[3] - p[3];
        ds.abs() <= self.tear_v || self.chord_fits([p[1], p[2]], [q[1], q[2]], [-1.0, -ds * self.depth_v])
    }

    /// The four corners of a cell, `00, 10, 01, 11`, joined along its four edges.
    #[inline(always)]
    pub fn cell(&self, c: [&[f32; 4]; 4]) -> bool {
        self.along_u(c[0], c[1]) && self.along_u(c[2], c[3]) && self.along_v(c[0], c[2]) && self.along_v(c[1], c[3])
    }

    /// `m_p`, `m_q`: the normals' (axis, z) components; `t`: the chord in the same slice.
    #[cold]
    fn chord_fits(&self, m_p: [f32; 2], m_q: [f32; 2], t: [f32; 2]) -> bool {
        let t2 = t[0] * t[0] + t[1] * t[1];
        let fits = |m: [f32; 2]| {
            let m2 = m[0] * m[0] + m[1] * m[1];
            let dot = m[0] * t[0] + m[1] * t[1];
            m2 >= 0.25 && dot * dot <= self.sine2 * m2 * t2
        };
        // A non-finite chord joins nothing (NaN compares false).
        t2.is_finite() && fits(m_p) && fits(m_q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joins() -> Joins {
        Joins {
            tear_u: 0.1,
            tear_v: 0.1,
            depth_u: 10.0,
            depth_v: 10.0,
            sine2: 0.3f32 * 0.3,
        }
    }

    /// Unit normal of a surface tilted by `deg` from facing the face, leaning toward +x.
    fn tilted(deg: f32, s: f32) -> [f32; 4] {
        let r = deg.to_radians();
        [r.sin(), 0.0, r.cos(), s]
    }

    #[test]
    fn small_steps_join_whatever_the_normals() {
        let j = joins();
        assert!(j.along_u(&[0.0, 0.0, 1.0, 0.5], &[1.0, 0.0, 0.0, 0.55]));
    }

    #[test]
    fn a_steep_flank_joins_a_discontinuity_does_not() {
        let j = joins();
        // A flank falling to the right by Δs = 0.5 (5 texels down per texel across): its
        // chord is (1, 0, -5); a normal perpendicular to it is (5, 0, 1)/|…|, tilted 78.7°.
        let n = tilted(78.69, 0.0);
        assert!(j.along_u(&n, &tilted(78.69, 0.5)));
        // Behind an edge: the far surface faces the face.
        assert!(!j.along_u(&n, &tilted(0.0, 0.5)));
        assert!(!j.along_u(&tilted(0.0, 0.0), &tilted(0.0, 0.5)));
        // The flank tilted the other way is a wall facing away from the step: no join.
        assert!(!j.along_u(&n, &tilted(-78.69, 0.5)));
    }

    #[test]
    fn along_v_uses_the_upward_tangent_axis() {
        let j = joins();
        // Falling downward in the image (v grows, tangent y shrinks) by Δs = 0.5: chord
        // (0, -1, -5), perpendicular normal (0, -5, 1)/|…|.
        let l = (26.0f32).sqrt();
        let n = [0.0, -5.0 / l, 1.0 / l, 0.0];
        let m = [0.0, -5.0 / l, 1.0 / l, 0.5];
        assert!(j.along_v(&n, &m));
        let flipped = [0.0, 5.0 / l, 1.0 / l, 0.5];
        assert!(!j.along_v(&[0.0, 5.0 / l, 1.0 / l, 0.0], &flipped));
    }

    #[test]
    fn walls_parallel_to_the_step_do_not_join() {
        let j = joins();
        // The silhouettes of a head and of the body behind it, one row apart: both normals
        // point sideways, perpendicular to any chord along v, but the surface does not
        // slope along v.
        assert!(!j.along_v(&[1.0, 0.0, 0.0, 0.1], &[0.995, 0.0, 0.1, 0.6]));
        assert!(!j.along_u(&[0.0, 1.0, 0.0, 0.1], &[0.0, 0.995, 0.1, 0.6]));
    }

    #[test]
    fn non_finite_never_joins() {
        let mut j = joins();
        j.depth_u = f32::INFINITY;
        assert!(!j.along_u(&tilted(90.0, 0.0), &tilted(90.0, 1.0)));
    }
}
