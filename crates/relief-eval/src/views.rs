//! The fixed view set (docs/results/README.md, "View set").
//!
//! * **Standard**: the 26 directions of a cube's 6 face centres, 12 edge midpoints and 8
//!   corners (unit vectors from the model's centre toward the eye), each at two distances:
//!   `near` = the framing distance (the model's bounding sphere fills the 40° field of view),
//!   `far` = 3 × and `distant` = [`DISTANT_FACTOR`] × the framing distance (the sphere spans
//!   a third and a quarter of the output's height). 78 views.
//! * **Grazing**: for each of the 6 box faces with outward normal `n`, the eye direction
//!   `cos θ·n + sin θ·t` with θ = 80°, 83°, 86°, 89° from `n`, where `t` is the unit diagonal
//!   of the two other axes (so the face is seen almost edge-on and its two neighbours at
//!   about 45°), at the near distance. 24 views.
//!
//! Every view looks at the centre of the model's bounding box.

use glam::Vec3;
use serde::Serialize;

/// Which subset a view belongs to (the rows of the tables are per class).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ViewClass {
    Near,
    Far,
    /// The model small on screen (its bounding sphere a quarter of the output's height).
    Distant,
    Grazing,
    /// Hard cases (eye inside the box, very distant eye, ...).
    Hard,
}

impl ViewClass {
    pub fn name(self) -> &'static str {
        match self {
            ViewClass::Near => "near",
            ViewClass::Far => "far",
            ViewClass::Distant => "distant",
            ViewClass::Grazing => "grazing",
            ViewClass::Hard => "hard",
        }
    }
}

/// One camera placement, relative to the model: `eye = centre + dir · distance_factor · framing`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct View {
    pub name: String,
    pub class: ViewClass,
    /// Unit vector from the model's centre toward the eye.
    pub dir: Vec3,
    /// Multiple of the framing distance.
    pub distance_factor: f32,
    /// Angle between the view direction and the normal of the face it is classified by:
    /// for standard views the nearest axis (0°, 45° or 54.7°), for grazing views θ.
    pub angle_deg: f32,
}

/// Which views to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewSet {
    Standard,
    Grazing,
    All,
}

impl std::str::FromStr for ViewSet {
    type Err = String;
    fn from_str(s: &str) -> Result<ViewSet, String> {
        match s {
            "standard" => Ok(ViewSet::Standard),
            "grazing" => Ok(ViewSet::Grazing),
            "all" => Ok(ViewSet::All),
            _ => Err(format!("unknown view set `{s}` (expected standard, grazing or all)")),
        }
    }
}

fn sign(c: i32) -> char {
    match c {
        1 => '+',
        -1 => '-',
        _ => '0',
    }
}

/// The 26 unit directions: 6 axes, 12 edges, 8 corners (in that order).
pub fn directions() -> Vec<(String, Vec3)> {
    let mut v: Vec<[i32; 3]> = Vec::new();
    for n in 1..=3 {
        for x in -1..=1 {
            for y in -1..=1 {
                for z in -1..=1 {
                    let c = [x, y, z];
                    if c.iter().filter(|&&k| k != 0).count() == n {
                        v.push(c);
                    }
                }
            }
        }
    }
    v.into_iter()
        .map(|c| {
            (
                format!("{}{}{}", sign(c[0]), sign(c[1]), sign(c[2])),
                Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32).normalize(),
            )
        })
        .collect()
}

fn axis_angle_deg(d: Vec3) -> f32 {
    d.abs().max_element().clamp(-1.0, 1.0).acos().to_degrees()
}

/// Multiple of the framing distance of the distant views.
pub const DISTANT_FACTOR: f32 = 4.0;

/// The standard views: 26 directions × {near (1×), far (3×), distant (4×)}.
pub fn standard() -> Vec<View> {
    let mut out = Vec::new();
    for (class, factor) in [(ViewClass::Near, 1.0), (ViewClass::Far, 3.0), (ViewClass::Distant, DISTANT_FACTOR)] {
        for (name, dir) in directions() {
            out.push(View {
                name: format!("{} {name}", class.name()),
                class,
                dir,
                distance_factor: factor,
                angle_deg: axis_angle_deg(dir),
            });
        }
    }
    out
}

/// The grazing angles, degrees from the face normal.
pub const GRAZING_ANGLES: [f32; 4] = [80.0, 83.0, 86.0, 89.0];

/// The grazing views: 6 faces × θ ∈ [`GRAZING_ANGLES`], near distance.
pub fn grazing() -> Vec<View> {
    let faces: [(&str, Vec3, Vec3); 6] = [
        ("+x", Vec3::X, Vec3::new(0.0, 1.0, 1.0)),
        ("-x", Vec3::NEG_X, Vec3::new(0.0, 1.0, -1.0)),
        ("+y", Vec3::Y, Vec3::new(1.0, 0.0, 1.0)),
        ("-y", Vec3::NEG_Y, Vec3::new(-1.0, 0.0, 1.0)),
        ("+z", Vec3::Z, Vec3::new(1.0, 1.0, 0.0)),
        ("-z", Vec3::NEG_Z, Vec3::new(-1.0, 1.0, 0.0)),
    ];
    let mut out = Vec::new();
    for (face, n, t) in faces {
        let t = t.normalize();
        for theta in GRAZING_ANGLES {
            let r = theta.to_radians();
            let dir = (n * r.cos() + t * r.sin()).normalize();
            out.push(View {
                name: format!("grazing {face} {theta:.0}°"),
                class: ViewClass::Grazing,
                dir,
                distance_factor: 1.0,
                angle_deg: theta,
            });
        }
    }
    out
}

pub fn select(set: ViewSet) -> Vec<View> {
    match set {
        ViewSet::Standard => standard(),
        ViewSet::Grazing => grazing(),
        ViewSet::All => {
            let mut v = standard();
            v.extend(grazing());
            v
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_set_has_the_documented_size_and_angles() {
        let d = directions();
        assert_eq!(d.len(), 26);
        assert!(d.iter().all(|(_, v)| (v.length() - 1.0).abs() < 1e-6));
        let s = standard();
        assert_eq!(s.len(), 78);
        assert_eq!(s.iter().filter(|v| v.angle_deg < 1e-3).count(), 18);
        assert_eq!(s.iter().filter(|v| (v.angle_deg - 45.0).abs() < 1e-3).count(), 36);
        assert_eq!(s.iter().filter(|v| (v.angle_deg - 54.7356).abs() < 1e-3).count(), 24);
        let g = grazing();
        assert_eq!(g.len(), 24);
        for v in &g {
            // The angle to the face it grazes is θ; the view direction is unit.
            let n_dot = v
                .dir
                .abs()
                .to_array()
                .into_iter()
                .fold(f32::INFINITY, |a, b| if b > 1e-4 { a.min(b) } else { a });
            assert!((n_dot.acos().to_degrees() - v.angle_deg).abs() < 1e-2, "{v:?}");
        }
        assert_eq!(select(ViewSet::All).len(), 102);
    }
}
