//! Hard cases: generated shapes and extreme views, reported with the same metrics, each
//! required to produce no NaN, no infinity (other than the PSNR of identical images) and no
//! panic.
//!
//! Shapes: a thin plate with a needle (parts under a texel thick), a torus (concave, not a
//! height field from any face), a flat quad (zero-thickness box); for precision, a cube 10⁵
//! and a bumpy sphere 10⁷ units from the origin (placed as an importer re-centres a far
//! model: the mesh's f64 origin moves), and spheres of radius 10⁻⁴ and 10⁶. Views (class `hard`): grazing at 89° to +y and 86° to
//! +x, an eye inside the box, a very distant eye (1000 × the framing distance), and a near
//! corner view as the control.

use glam::{DVec3, Vec2, Vec3, Vec4};
use relief_mesh::{shapes, Material, Mesh};

use crate::eval::ModelInput;
use crate::views::{View, ViewClass};

fn material(color: Vec4) -> Material {
    Material {
        base_color_factor: color,
        ..Material::default()
    }
}

pub fn sphere(centre: DVec3, r: f64, color: Vec4) -> Mesh {
    shapes::sphere(centre, r, 48, 24, material(color))
}

pub fn torus(big_r: f64, r: f64, color: Vec4) -> Mesh {
    shapes::torus(big_r, r, 64, 32, material(color))
}

fn cuboid(lo: DVec3, hi: DVec3, color: Vec4) -> Mesh {
    shapes::cuboid(lo, hi, material(color))
}

fn input(name: &str, mesh: Mesh) -> ModelInput {
    ModelInput::generated(name, mesh)
}

/// The hard-case shapes.
pub fn models() -> Vec<ModelInput> {
    let c = Vec4::new(0.8, 0.6, 0.3, 1.0);
    let mut thin = cuboid(DVec3::new(-0.5, -0.004, -0.5), DVec3::new(0.5, 0.004, 0.5), c);
    thin.append(cuboid(DVec3::new(-0.004, 0.0, -0.004), DVec3::new(0.004, 0.6, 0.004), c));
    let mut flat = Mesh {
        materials: vec![material(c)],
        ..Default::default()
    };
    for (x, z) in [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
        flat.positions.push(Vec3::new(x, 0.0, z));
        flat.normals.push(Vec3::Y);
        flat.uvs.push(Vec2::ZERO);
        flat.colors.push(Vec4::ONE);
    }
    flat.triangles = vec![[0, 2, 1], [0, 3, 2]];
    flat.triangle_materials = vec![0, 0];
    let far = cuboid(DVec3::splat(-0.5), DVec3::splat(0.5), c).translated(DVec3::splat(1e5));
    let bumpy = shapes::parametric(48, 24, material(c), |s, t| {
        let (phi, theta) = (2.0 * std::f64::consts::PI * s, std::f64::consts::PI * t);
        let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
        (d * (1.0 + 0.1 * (4.0 * phi).sin() * (3.0 * theta).sin()), d)
    });
    let geo = bumpy.translated(DVec3::new(1e7, 5e6, -1e7));
    vec![
        input("hard-thin", thin),
        input("hard-torus", torus(0.4, 0.15, c)),
        input("hard-flat", flat),
        input("hard-far-1e5", far),
        input("hard-far-1e7", geo),
        input("hard-tiny-1e-4", sphere(DVec3::ZERO, 1e-4, c)),
        input("hard-huge-1e6", sphere(DVec3::ZERO, 1e6, c)),
    ]
}

/// The hard-case views.
pub fn views() -> Vec<View> {
    let graze = |n: Vec3, t: Vec3, deg: f32| (n * deg.to_radians().cos() + t.normalize() * deg.to_radians().sin()).normalize();
    let v = |name: &str, dir: Vec3, factor: f32, angle: f32| View {
        name: name.into(),
        class: ViewClass::Hard,
        dir: dir.normalize(),
        distance_factor: factor,
        angle_deg: angle,
    };
    vec![
        v("control near +++", Vec3::ONE, 1.0, 54.7),
        v("grazing +y 89°", graze(Vec3::Y, Vec3::new(1.0, 0.0, 1.0), 89.0), 1.0, 89.0),
        v("grazing +x 86°", graze(Vec3::X, Vec3::new(0.0, 1.0, 1.0), 86.0), 1.0, 86.0),
        v("eye inside the box", Vec3::new(0.3, 0.2, 1.0), 0.02, 0.0),
        v("distant eye ×1000", Vec3::new(0.3, 0.5, 1.0), 1000.0, 0.0),
    ]
}
