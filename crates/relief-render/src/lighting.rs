//! Lights and the Blinn–Phong material shared by the relief and mesh renderers.
//!
//! Colour (linear) = `ka·ambient·albedo + Σ_lights colour·(kd·albedo·max(n·l, 0) +
//! ks·max(n·h, 0)^shininess)`, `h = normalize(l + v)`, no attenuation. The WGSL is one module
//! (`shaders/lighting.wgsl`) included by both pipelines; the relief shader evaluates it in
//! the face's tangent space, the mesh shader in world space (both orthonormal, so the two
//! agree for the same surface).

use std::str::FromStr;

use glam::{DVec3, Vec3};
use serde::Serialize;

/// Most lights one frame can use.
pub const MAX_LIGHTS: usize = 4;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Light {
    /// Light arriving from direction `toward` (world space, pointing at the light).
    Directional { toward: Vec3, color: Vec3 },
    /// A point light at `position` (world space, f64 like the camera).
    Point { position: DVec3, color: Vec3 },
}

impl Light {
    pub fn directional(toward: Vec3, color: Vec3) -> Light {
        Light::Directional {
            toward: toward.normalize_or(Vec3::Y),
            color,
        }
    }

    /// The default light for a camera: white, from above-left behind the eye.
    pub fn key_light(eye: DVec3, target: DVec3) -> Light {
        let back = (eye - target).normalize_or(DVec3::Z).as_vec3();
        let right = Vec3::Y.cross(back).normalize_or(Vec3::X);
        Light::directional(back + 0.6 * Vec3::Y - 0.4 * right, Vec3::ONE)
    }

    /// The light for the GPU, which draws relative to `eye` (a point light's position
    /// has the eye subtracted in f64).
    pub(crate) fn raw(&self, eye: DVec3) -> LightRaw {
        match *self {
            Light::Directional { toward, color } => LightRaw {
                position: toward.normalize_or(Vec3::Y).extend(0.0).into(),
                color: color.extend(1.0).into(),
            },
            Light::Point { position, color } => LightRaw {
                position: (position - eye).as_vec3().extend(1.0).into(),
                color: color.extend(1.0).into(),
            },
        }
    }
}

/// `dir:X,Y,Z[:R,G,B]` or `point:X,Y,Z[:R,G,B]` (world space; colour linear, default white).
impl FromStr for Light {
    type Err = String;
    fn from_str(s: &str) -> Result<Light, String> {
        let bad = || format!("bad light `{s}`: expected dir:X,Y,Z[:R,G,B] or point:X,Y,Z[:R,G,B]");
        let mut parts = s.split(':');
        let kind = parts.next().ok_or_else(bad)?;
        let v = parse_vec3(parts.next().ok_or_else(bad)?).ok_or_else(bad)?;
        let color = match parts.next() {
            Some(c) => parse_vec3(c).ok_or_else(bad)?.as_vec3(),
            None => Vec3::ONE,
        };
        if parts.next().is_some() {
            return Err(bad());
        }
        match kind {
            "dir" | "directional" => {
                if v.length_squared() == 0.0 {
                    return Err(format!("bad light `{s}`: the direction is zero"));
                }
                Ok(Light::directional(v.as_vec3(), color))
            }
            "point" => Ok(Light::Point { position: v, color }),
            _ => Err(bad()),
        }
    }
}

/// `X,Y,Z` of finite numbers, read in f64.
pub fn parse_vec3(s: &str) -> Option<DVec3> {
    let v: Vec<f64> = s.split(',').map(|x| x.trim().parse::<f64>()).collect::<Result<_, _>>().ok()?;
    (v.len() == 3 && v.iter().all(|x| x.is_finite())).then(|| DVec3::new(v[0], v[1], v[2]))
}

/// Blinn–Phong coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Material {
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
}

impl Default for Material {
    fn default() -> Material {
        Material {
            ambient: 0.15,
            diffuse: 0.85,
            specular: 0.2,
            shininess: 32.0,
        }
    }
}

/// `ka,kd,ks,shininess`.
impl FromStr for Material {
    type Err = String;
    fn from_str(s: &str) -> Result<Material, String> {
        let v: Vec<f32> = s
            .split(',')
            .map(|x| x.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("bad material `{s}`: {e}"))?;
        match v[..] {
            [ambient, diffuse, specular, shininess] if v.iter().all(|x| x.is_finite() && *x >= 0.0) => Ok(Material {
                ambient,
                diffuse,
                specular,
                shininess,
            }),
            _ => Err(format!("bad material `{s}`: expected four non-negative numbers ka,kd,ks,shininess")),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct LightRaw {
    /// xyz: direction toward the light (w = 0) or position (w = 1).
    pub position: [f32; 4],
    pub color: [f32; 4],
}
