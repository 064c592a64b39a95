//! The bake box and the frames of its six faces.
//!
//! A surface point seen by texel coordinates `(u, v)` (continuous, in texels, origin at the
//! top-left corner of texel (0, 0)) at normalised depth `s` in [0, 1] is
//!
//! ```text
//! x = Cs + u·a + v·b + s·f,        f = −n · extent_n
//! ```
//!
//! where `n` is the face's outward normal and `extent_n` the box extent along `n`. `a` points
//! to the viewer's right and `b` down when the face is seen from outside, so images read
//! unmirrored. The tangent frame for normals is `(x, y, z) = (â, n × â, n)`: x right, y up,
//! z out of the face, like an ordinary tangent-space normal map.

use glam::{DVec3, IVec3, Vec3};
use serde::{Deserialize, Serialize};

/// One of the six faces of the bake box, named by its outward normal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Face {
    #[serde(rename = "+x")]
    PosX,
    #[serde(rename = "-x")]
    NegX,
    #[serde(rename = "+y")]
    PosY,
    #[serde(rename = "-y")]
    NegY,
    #[serde(rename = "+z")]
    PosZ,
    #[serde(rename = "-z")]
    NegZ,
}

impl Face {
    pub const ALL: [Face; 6] = [Face::PosX, Face::NegX, Face::PosY, Face::NegY, Face::PosZ, Face::NegZ];

    /// The name used on the command line and in the manifest: `+x`, `-x`, …
    pub fn name(self) -> &'static str {
        match self {
            Face::PosX => "+x",
            Face::NegX => "-x",
            Face::PosY => "+y",
            Face::NegY => "-y",
            Face::PosZ => "+z",
            Face::NegZ => "-z",
        }
    }

    /// The stem of the face's files inside the asset directory: `px`, `nx`, …
    pub fn file_stem(self) -> &'static str {
        match self {
            Face::PosX => "px",
            Face::NegX => "nx",
            Face::PosY => "py",
            Face::NegY => "ny",
            Face::PosZ => "pz",
            Face::NegZ => "nz",
        }
    }

    pub fn from_name(name: &str) -> Option<Face> {
        Face::ALL.into_iter().find(|f| f.name() == name || f.file_stem() == name)
    }

    /// Axis index of the normal: 0 = x, 1 = y, 2 = z.
    pub fn axis(self) -> usize {
        match self {
            Face::PosX | Face::NegX => 0,
            Face::PosY | Face::NegY => 1,
            Face::PosZ | Face::NegZ => 2,
        }
    }

    pub fn is_positive(self) -> bool {
        matches!(self, Face::PosX | Face::PosY | Face::PosZ)
    }

    pub fn normal(self) -> Vec3 {
        let mut n = Vec3::ZERO;
        n[self.axis()] = if self.is_positive() { 1.0 } else { -1.0 };
        n
    }

    /// (right, up) unit vectors of the face as seen from outside, looking along −n.
    /// right × up = n (a right-handed frame), so the image is not mirrored.
    pub fn right_up(self) -> (IVec3, IVec3) {
        match self {
            Face::PosX => (IVec3::new(0, 0, -1), IVec3::Y),
            Face::NegX => (IVec3::Z, IVec3::Y),
            Face::PosY => (IVec3::X, IVec3::new(0, 0, -1)),
            Face::NegY => (IVec3::X, IVec3::Z),
            Face::PosZ => (IVec3::X, IVec3::Y),
            Face::NegZ => (IVec3::new(-1, 0, 0), IVec3::Y),
        }
    }

    /// The face on the opposite side of the box.
    pub fn opposite(self) -> Face {
        match self {
            Face::PosX => Face::NegX,
            Face::NegX => Face::PosX,
            Face::PosY => Face::NegY,
            Face::NegY => Face::PosY,
            Face::PosZ => Face::NegZ,
            Face::NegZ => Face::PosZ,
        }
    }
}

impl std::fmt::Display for Face {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The bake box: an axis-aligned box whose sides are whole numbers of square texels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReliefBox {
    /// Minimum corner, object space.
    pub min: DVec3,
    /// Edge length of one (square) texel, object units.
    pub texel_size: f64,
    /// Number of texels along x, y and z.
    pub texels: [u32; 3],
}

impl ReliefBox {
    /// The box for a mesh with bounds `[lo, hi]` baked at `resolution` texels along the
    /// longest side: padded by half a texel on every side (so surfaces lying on the box are
    /// still hit), then grown symmetrically to whole texels. A zero-thickness axis gets one
    /// texel, so flat meshes have a box of finite depth.
    pub fn fit(lo: DVec3, hi: DVec3, resolution: u32) -> ReliefBox {
        let resolution = resolution.max(1);
        let size = (hi - lo).max(DVec3::ZERO);
        let longest = size.max_element();
        // Texel size such that the padded longest side spans exactly `resolution` texels.
        let texel_size = if longest > 0.0 {
            longest / (resolution as f64 - 1.0).max(0.5)
        } else {
            // A single point: any positive size works; keep it relative to the coordinates.
            (lo.abs().max_element() * 1e-6).max(1e-6)
        };
        let mut texels = [0u32; 3];
        let mut min = DVec3::ZERO;
        for axis in 0..3 {
            let padded = size[axis] + texel_size;
            let n = ((padded / texel_size) - 1e-9).ceil().max(1.0);
            let n = n.min(resolution.max(1) as f64).max(1.0);
            texels[axis] = n as u32;
            let centre = 0.5 * (lo[axis] + hi[axis]);
            min[axis] = centre - 0.5 * n * texel_size;
        }
        ReliefBox { min, texel_size, texels }
    }

    pub fn size(&self) -> DVec3 {
        DVec3::new(self.texels[0] as f64, self.texels[1] as f64, self.texels[2] as f64) * self.texel_size
    }

    pub fn max(&self) -> DVec3 {
        self.min + self.size()
    }

    pub fn centre(&self) -> DVec3 {
        self.min + 0.5 * self.size()
    }

    /// The frame of one face.
    pub fn frame(&self, face: Face) -> FaceFrame {
        let (right, up) = face.right_up();
        let n = face.normal().as_dvec3();
        let size = self.size();
        let axis = face.axis();
        let right_axis = (0..3).find(|&i| right[i] != 0).unwrap();
        let up_axis = (0..3).find(|&i| up[i] != 0).unwrap();
        let width = self.texels[right_axis];
        let height = self.texels[up_axis];
        let t = self.texel_size;
        let a = right.as_dvec3() * t;
        let b = -up.as_dvec3() * t;
        // Cs: the corner on the face plane that is top-left seen from outside.
        let mut origin = self.min;
        if face.is_positive() {
            origin[axis] += size[axis];
        }
        if right[right_axis] < 0 {
            origin[right_axis] += size[right_axis];
        }
        if up[up_axis] > 0 {
            origin[up_axis] += size[up_axis];
        }
        let depth_extent = size[axis];
        FaceFrame {
            face,
            width,
            height,
            origin,
            a,
            b,
            f: -n * depth_extent,
            normal: n,
        }
    }

    pub fn frames(&self) -> [FaceFrame; 6] {
        Face::ALL.map(|f| self.frame(f))
    }
}

/// The frame of one face: where texel `(u, v)` at depth `s` lies in object space.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceFrame {
    pub face: Face,
    /// Texels along `a` (image columns).
    pub width: u32,
    /// Texels along `b` (image rows).
    pub height: u32,
    /// `Cs`: the top-left corner of texel (0, 0) on the face plane.
    pub origin: DVec3,
    /// One texel step along u (image x, to the right seen from outside).
    pub a: DVec3,
    /// One texel step along v (image y, downward seen from outside).
    pub b: DVec3,
    /// Inward displacement for depth 1: `−n · extent`.
    pub f: DVec3,
    /// Outward unit normal `n`.
    pub normal: DVec3,
}

impl FaceFrame {
    /// The object-space point of continuous texel coordinates `(u, v)` at depth `s`.
    pub fn point(&self, u: f64, v: f64, s: f64) -> DVec3 {
        self.origin + u * self.a + v * self.b + s * self.f
    }

    /// The frame of level of detail `level` (docs/format.md, "Levels"): texels `2^level`
    /// times as large along `a` and `b`, on the same plane origin and depth axis, and
    /// `ceil(width / 2^level)` × `ceil(height / 2^level)` of them, so texel `(i, j)` of the
    /// level covers the base texels `[2^level·i, 2^level·(i + 1))` × the same along `v` (the
    /// last row and column may overhang the base rectangle; there the level is empty).
    pub fn level(&self, level: u32) -> FaceFrame {
        let scale = (1u64 << level.min(31)) as f64;
        let side = |n: u32| (n as u64).div_ceil(1u64 << level.min(31)) as u32;
        FaceFrame {
            width: side(self.width),
            height: side(self.height),
            a: self.a * scale,
            b: self.b * scale,
            ..*self
        }
    }

    /// The box extent along the normal: the object-space length of depth 1.
    pub fn depth_extent(&self) -> f64 {
        self.f.length()
    }

    /// Whether some of the face's relief may be seen from `eye` (object space): the eye is
    /// on the outward side of the box's opposite side, the face's deepest plane. The
    /// renderer draws exactly these faces (behind the face plane itself it warps from an
    /// inner plane, beyond the eye).
    pub fn relief_may_show(&self, eye: DVec3) -> bool {
        self.normal.dot(eye - self.origin) > -self.depth_extent()
    }

    /// Unit tangent frame (x, y, z) = (â, n × â, n) of the normal map.
    pub fn tangent_frame(&self) -> (DVec3, DVec3, DVec3) {
        let x = self.a.normalize();
        let z = self.normal;
        (x, z.cross(x), z)
    }

    /// An object-space direction in this face's tangent frame.
    pub fn to_tangent(&self, d: DVec3) -> DVec3 {
        let (x, y, z) = self.tangent_frame();
        DVec3::new(d.dot(x), d.dot(y), d.dot(z))
    }

    /// A tangent-space direction in object space.
    pub fn from_tangent(&self, t: DVec3) -> DVec3 {
        let (x, y, z) = self.tangent_frame();
        x * t.x + y * t.y + z * t.z
    }

    /// Continuous texel coordinates and depth of an object-space point.
    pub fn locate(&self, p: DVec3) -> (f64, f64, f64) {
        let d = p - self.origin;
        (
            d.dot(self.a) / self.a.length_squared(),
            d.dot(self.b) / self.b.length_squared(),
            d.dot(self.f) / self.f.length_squared(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_box() -> ReliefBox {
        ReliefBox::fit(DVec3::new(-1.0, -2.0, 0.5), DVec3::new(3.0, 1.0, 0.5), 64)
    }

    #[test]
    fn fit_pads_and_keeps_square_texels() {
        let b = test_box();
        assert_eq!(b.texels[0], 64);
        assert!(b.min.x < -1.0 && b.max().x > 3.0);
        assert!(b.min.y < -2.0 && b.max().y > 1.0);
        // The flat axis gets one texel of thickness.
        assert_eq!(b.texels[2], 1);
        assert!((b.size().z - b.texel_size).abs() < 1e-12);
    }

    #[test]
    fn frames_are_right_handed_and_cover_the_box() {
        let b = test_box();
        for frame in b.frames() {
            let n = frame.normal;
            // a × b points inward for an unmirrored image seen from outside (b is "down").
            let cross = frame.a.cross(frame.b).normalize();
            assert!((cross + n).length() < 1e-12, "{:?}", frame.face);
            // Tangent frame is right-handed with z = n.
            let (x, y, z) = frame.tangent_frame();
            assert!((x.cross(y) - z).length() < 1e-12);
            // Every corner of the face rectangle lies on the box boundary, the far side at depth 1.
            for (u, v) in [
                (0.0, 0.0),
                (frame.width as f64, 0.0),
                (0.0, frame.height as f64),
                (frame.width as f64, frame.height as f64),
            ] {
                for s in [0.0, 1.0] {
                    let p = frame.point(u, v, s);
                    let inside = (p - b.min).min_element() > -1e-9 && (b.max() - p).min_element() > -1e-9;
                    assert!(inside, "{:?} ({u},{v},{s}) -> {p:?}", frame.face);
                }
            }
            let (u, v, s) = frame.locate(frame.point(1.5, 2.25, 0.75));
            assert!((u - 1.5).abs() < 1e-9 && (v - 2.25).abs() < 1e-9 && (s - 0.75).abs() < 1e-9);
        }
    }

    #[test]
    fn plus_z_face_reads_like_a_photo() {
        let b = ReliefBox::fit(DVec3::ZERO, DVec3::ONE, 8);
        let f = b.frame(Face::PosZ);
        // top-left seen from +z is (min x, max y, max z)
        assert!((f.origin - DVec3::new(b.min.x, b.max().y, b.max().z)).length() < 1e-12);
        assert!(f.a.x > 0.0 && f.b.y < 0.0);
    }

    /// The worked example of docs/format.md, number for number.
    #[test]
    fn worked_example_in_the_format_spec() {
        let b = ReliefBox::fit(DVec3::new(-1.0, -0.5, -0.5), DVec3::new(1.0, 0.5, 0.5), 8);
        assert!((b.texel_size - 2.0 / 7.0).abs() < 1e-12);
        assert_eq!(b.texels, [8, 5, 5]);
        let f = b.frame(Face::PosZ);
        assert_eq!((f.width, f.height), (8, 5));
        assert!((f.origin - DVec3::new(-8.0 / 7.0, 5.0 / 7.0, 5.0 / 7.0)).length() < 1e-12);
        assert!((f.f - DVec3::new(0.0, 0.0, -10.0 / 7.0)).length() < 1e-12);
        let p = f.point(3.5, 1.5, 0.3);
        assert!((p - DVec3::new(-1.0 / 7.0, 2.0 / 7.0, 2.0 / 7.0)).length() < 1e-12, "{p:?}");
        let n = f.from_tangent(DVec3::new(0.6, 0.0, 0.8));
        assert!((n - DVec3::new(0.6, 0.0, 0.8)).length() < 1e-12);
    }

    #[test]
    fn names_round_trip() {
        for f in Face::ALL {
            assert_eq!(Face::from_name(f.name()), Some(f));
            assert_eq!(Face::from_name(f.file_stem()), Some(f));
            assert_eq!(f.opposite().opposite(), f);
        }
    }
}
