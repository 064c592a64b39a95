//! Casting one face: K×K sub-samples per texel, nearest depth cluster, averaging.

use glam::{DVec3, Vec3, Vec4};
use rayon::prelude::*;
use relief_core::{FaceFrame, ReliefTexture};
use relief_mesh::linear_to_srgb;

use crate::scene::{Hit, Scene};

/// Two hit sub-samples of one texel belong to different surfaces when their depths differ
/// by more than this many texels with no sample in between (gaps on a steep but
/// continuous slope stay below it; a silhouette over a far background does not).
const CLUSTER_GAP_TEXELS: f32 = 2.0;

pub fn bake_face(scene: &Scene, frame: &FaceFrame, samples: u32, progress: &(dyn Fn(u64) + Sync)) -> ReliefTexture {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut tex = ReliefTexture::empty(frame.width, frame.height);
    let k = samples as usize;
    let dir = (-frame.normal).as_vec3();
    let extent = frame.depth_extent();
    // Rays start on the face plane and stop at the far side of the box.
    let tmax = extent as f32;
    let texel = frame.a.length() as f32;
    let gap = CLUSTER_GAP_TEXELS * texel;
    let (tx, ty, tz) = frame.tangent_frame();
    let (tx, ty, tz) = (tx.as_vec3(), ty.as_vec3(), tz.as_vec3());
    let origin = frame.origin;
    let (a, b) = (frame.a, frame.b);
    let inv_k = 1.0 / k as f64;

    tex.color
        .par_chunks_mut(w)
        .zip(tex.normal_depth.par_chunks_mut(w))
        .enumerate()
        .for_each_init(
            || Vec::with_capacity(k * k),
            |hits: &mut Vec<Hit>, (y, (crow, ndrow))| {
                for x in 0..w {
                    hits.clear();
                    for j in 0..k {
                        for i in 0..k {
                            let u = x as f64 + (i as f64 + 0.5) * inv_k;
                            let v = y as f64 + (j as f64 + 0.5) * inv_k;
                            // Positions relative to the box corner are computed in f64
                            // so far-from-origin models keep their precision.
                            let p: DVec3 = origin + a * u + b * v;
                            if let Some(hit) = scene.trace(p.as_vec3(), dir, tmax) {
                                hits.push(hit);
                            }
                        }
                    }
                    if hits.is_empty() {
                        continue;
                    }
                    let coverage = hits.len() as f32 / (k * k) as f32;
                    // Sort by depth (stable and total, so the result is deterministic) and
                    // keep the nearest cluster.
                    hits.sort_by(|p, q| p.t.total_cmp(&q.t));
                    let mut n = 1;
                    while n < hits.len() && hits[n].t - hits[n - 1].t <= gap {
                        n += 1;
                    }
                    let cluster = &hits[..n];
                    let mut color = Vec4::ZERO;
                    let mut normal = Vec3::ZERO;
                    let mut t = 0.0f64;
                    for hit in cluster {
                        color += hit.color;
                        normal += hit.normal;
                        t += hit.t as f64;
                    }
                    let inv = 1.0 / n as f32;
                    color *= inv;
                    let normal = normal.normalize_or(hits[0].normal);
                    let nt = Vec3::new(normal.dot(tx), normal.dot(ty), normal.dot(tz)).normalize_or(Vec3::Z);
                    let depth = ((t / n as f64) / extent).clamp(0.0, 1.0) as f32;
                    crow[x] = [linear_to_srgb(color.x), linear_to_srgb(color.y), linear_to_srgb(color.z), (coverage * 255.0).round() as u8];
                    ndrow[x] = [nt.x, nt.y, nt.z, depth];
                }
                progress(1);
            },
        );
    let _ = h;
    tex
}
