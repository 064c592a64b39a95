//! The [`Warper`]: owns every buffer, so a frame allocates nothing once warmed up.

use glam::{DVec3, DVec4};
use rayon::prelude::*;
use relief_core::{Face, FaceFrame, ReliefTexture};

use crate::buffers::{Plane, SrcPlane};
use crate::coefficients::{Coefficients, Skip};
use crate::inner;
use crate::joins::Joins;
use crate::kernel::row_coverage;
use crate::map::{AxisMap, Lut, PosFn};
use crate::one_pass::{self, OnePass};
use crate::order::split;
use crate::reference::Reference;
use crate::skins::Skins;
use crate::target::{Coverage, Placement};
use crate::two_pass::{two_pass, Pass, Scratch};
use crate::variant::Variant;

/// Tuning of the warp. The defaults are what the tests and benchmarks use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarpOptions {
    /// A step between neighbouring texels whose depth changes by more than this many texel
    /// sizes is a tear (a discontinuity): nothing is interpolated across it.
    pub tear_slope: f64,
    /// A steeper step is still joined (interpolated, not torn) when both texels' normals lie
    /// within `asin(join_sine)` of the chord between them: a continuous flank the face sees
    /// nearly edge-on (one-pass and reference; see docs/prewarp.md). 0 turns this off.
    pub join_sine: f64,
    /// Feathered silhouettes (one-pass and reference): empty texels next to covered ones
    /// become zero-coverage corners of drawn cells, so the silhouette falls within a texel
    /// where the edge texels' coverage puts it (see docs/prewarp.md §5). The target grows
    /// by a texel on each side for them.
    pub feather_edges: bool,
    /// Evaluate positions through per-frame lookup tables over quantised depth instead of
    /// directly (two-pass variants only). Off by default: measured slower on the benchmark
    /// machine, and lossy (see docs/prewarp.md).
    pub lut: bool,
    /// Also produce, per target texel, the source texel coordinates it came from
    /// ([`WarpedFace::source_uv`]); costs time, meant for evaluation.
    pub track_source: bool,
    /// Warp a face whose plane the eye is behind (or on) onto an inner plane parallel to
    /// it, when some of its relief lies a texel or more beyond the eye: the texels beyond
    /// the eye are drawn, the rest dropped ([`WarpedFace::plane_depth`], docs/prewarp.md §2).
    /// Off, such a face is skipped with [`Skip::Behind`] or [`Skip::EdgeOn`].
    pub inner_planes: bool,
    /// One-pass, through [`Warper::warp_object`]: draw torn cells with four covered corners
    /// as skins, except where another face of the object sees past them (`crate::skins`,
    /// docs/prewarp.md §4).
    pub skins: bool,
    /// Carve skins where another face sees past them. Off, every skin is drawn (a rubber
    /// sheet over every tear); for tests and comparisons.
    pub carve_skins: bool,
}

impl Default for WarpOptions {
    fn default() -> WarpOptions {
        WarpOptions {
            tear_slope: 4.0,
            join_sine: 0.2,
            feather_edges: true,
            lut: false,
            track_source: false,
            inner_planes: true,
            skins: true,
            carve_skins: true,
        }
    }
}

/// One face pre-warped for one eye: an image lying in the face plane, possibly beyond the
/// face rectangle. Draw the quad `Cs + [origin_u, origin_u + width]·a + [origin_v, origin_v
/// + height]·b` textured with it. Target texel `(x, y)` has its centre at source texel
/// coordinates `(origin_u + (x + 0.5)·width/target_width, origin_v + (y + 0.5)·height/target_height)`.
#[derive(Clone, Debug)]
pub struct WarpedFace {
    pub face: Face,
    pub variant: Variant,
    /// The coefficients used; for the depth of a fragment at plane point `P` with warped
    /// depth `s`: `X = Ct + (1 + k3·s)(P − Ct)` ([`Coefficients::surface_point`]).
    pub coefficients: Coefficients,
    /// Placement in source texel units in the face plane.
    pub origin_u: f64,
    pub origin_v: f64,
    pub width: f64,
    pub height: f64,
    /// Target size in texels (0 × 0: nothing covered, draw nothing). One target texel is
    /// one source texel unless the size cap (twice the source per axis) forced it larger.
    pub target_width: u32,
    pub target_height: u32,
    /// The plane the target lies in, whose texel coordinates the placement uses: the face's
    /// own frame, or, when the eye is behind the face plane, the frame moved in to
    /// [`plane_depth`](Self::plane_depth) (its depths then run from that plane).
    pub frame: FaceFrame,
    /// Depth `s_p` (of the face's own frame) of the plane warped into: 0 for the face plane;
    /// above 0 for an inner plane ([`WarpOptions::inner_planes`]), when only the texels at
    /// `s_p` and deeper were warped.
    pub plane_depth: f64,
    plane: Plane,
}

impl WarpedFace {
    fn new() -> WarpedFace {
        WarpedFace {
            face: Face::PosZ,
            variant: Variant::TwoPass,
            coefficients: Coefficients::placeholder(),
            origin_u: 0.0,
            origin_v: 0.0,
            width: 0.0,
            height: 0.0,
            target_width: 0,
            target_height: 0,
            frame: FaceFrame {
                face: Face::PosZ,
                width: 0,
                height: 0,
                origin: DVec3::ZERO,
                a: DVec3::X,
                b: DVec3::NEG_Y,
                f: DVec3::NEG_Z,
                normal: DVec3::Z,
            },
            plane_depth: 0.0,
            plane: Plane::default(),
        }
    }

    /// RGBA8 per target texel, row-major: sRGB colour, alpha = coverage (0 = empty).
    pub fn color(&self) -> &[[u8; 4]] {
        &self.plane.color
    }

    /// Tangent-space normal (interpolated, not renormalised) and warped depth `s` per texel.
    /// Empty texels hold (0, 0, 1, 1).
    pub fn normal_depth(&self) -> &[[f32; 4]] {
        &self.plane.nd
    }

    /// Source texel coordinates `(u, v)` per target texel, when
    /// [`WarpOptions::track_source`] is on.
    pub fn source_uv(&self) -> Option<&[[f32; 2]]> {
        (!self.plane.uv.is_empty()).then_some(&self.plane.uv[..])
    }

    /// Nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.target_width == 0 || self.target_height == 0
    }

    /// Source texel coordinates of the centre of target texel `(x, y)`.
    pub fn texel_centre(&self, x: u32, y: u32) -> (f64, f64) {
        let su = self.width / self.target_width.max(1) as f64;
        let sv = self.height / self.target_height.max(1) as f64;
        (self.origin_u + (x as f64 + 0.5) * su, self.origin_v + (y as f64 + 0.5) * sv)
    }

    /// Object-space corners of the quad to draw, in [`frame`](Self::frame)'s plane: top-left,
    /// top-right, bottom-left, bottom-right.
    pub fn quad(&self) -> [DVec3; 4] {
        let frame = &self.frame;
        let p = |u: f64, v: f64| frame.origin + u * frame.a + v * frame.b;
        let (u0, v0, u1, v1) = (
            self.origin_u,
            self.origin_v,
            self.origin_u + self.width,
            self.origin_v + self.height,
        );
        [p(u0, v0), p(u1, v0), p(u0, v1), p(u1, v1)]
    }
}

/// Per-face scratch and output.
#[derive(Clone, Debug)]
struct Slot {
    inter: Plane,
    scratch: Scratch,
    pos: Vec<[f32; 2]>,
    prep: Vec<one_pass::Prep>,
    reach: Vec<[f32; 2]>,
    zbuf: Vec<f32>,
    lut_u: Lut,
    lut_v: Lut,
    /// The face's texture seen from an inner plane (`inner::inset_texture`).
    inner: ReliefTexture,
    out: WarpedFace,
    result: Result<(), Skip>,
}

impl Slot {
    fn new() -> Slot {
        Slot {
            inter: Plane::default(),
            scratch: Scratch::default(),
            pos: Vec::new(),
            prep: Vec::new(),
            reach: Vec::new(),
            zbuf: Vec::new(),
            lut_u: Lut::default(),
            lut_v: Lut::default(),
            inner: ReliefTexture::empty(0, 0),
            out: WarpedFace::new(),
            result: Err(Skip::EdgeOn),
        }
    }
}

/// Pre-warps faces, reusing its buffers frame to frame. One `Warper` per thread of frames;
/// each call parallelises internally with rayon (in the current pool).
#[derive(Clone, Debug)]
pub struct Warper {
    slots: Vec<Slot>,
    options: WarpOptions,
}

impl Default for Warper {
    fn default() -> Warper {
        Warper::new()
    }
}

impl Warper {
    pub fn new() -> Warper {
        Warper::with_options(WarpOptions::default())
    }

    pub fn with_options(options: WarpOptions) -> Warper {
        Warper {
            slots: vec![Slot::new()],
            options,
        }
    }

    pub fn options(&self) -> &WarpOptions {
        &self.options
    }

    pub fn set_options(&mut self, options: WarpOptions) {
        self.options = options;
    }

    /// Pre-warp one face for an eye in object space.
    pub fn warp(&mut self, frame: &FaceFrame, tex: &ReliefTexture, eye: DVec3, variant: Variant) -> Result<&WarpedFace, Skip> {
        self.warp_homogeneous(frame, tex, eye.extend(1.0), variant)
    }

    /// Pre-warp one face for a homogeneous eye (`w = 0`: an eye at infinity in direction
    /// `xyz`, i.e. an orthographic view).
    pub fn warp_homogeneous(&mut self, frame: &FaceFrame, tex: &ReliefTexture, eye: DVec4, variant: Variant) -> Result<&WarpedFace, Skip> {
        let options = self.options;
        let slot = &mut self.slots[0];
        slot.result = run(slot, frame, tex, eye, variant, &options, Context::NONE);
        slot.result.map(|_| &slot.out)
    }

    /// Pre-warp several faces for one eye, in parallel; the results come in input order.
    /// Each input gets its own buffers (a repeated face is fine).
    pub fn warp_faces(
        &mut self,
        faces: &[(&FaceFrame, &ReliefTexture)],
        eye: DVec3,
        variant: Variant,
    ) -> impl ExactSizeIterator<Item = Result<&WarpedFace, Skip>> + '_ {
        self.run_slots(faces.len(), eye, variant, |k| Some((faces[k].0, faces[k].1, Context::NONE)));
        self.results(faces.len())
    }

    /// Pre-warp the faces `which` (indices into `faces`) of one object for one eye, in
    /// parallel; the results come in the order of `which`. `faces` are all the object's
    /// faces: one-pass uses the others to carve its skins ([`WarpOptions::skins`]).
    pub fn warp_object(
        &mut self,
        faces: &[(&FaceFrame, &ReliefTexture)],
        which: &[usize],
        eye: DVec3,
        variant: Variant,
    ) -> impl ExactSizeIterator<Item = Result<&WarpedFace, Skip>> + '_ {
        self.warp_layers(faces, &[], which, &[], eye, variant)
    }

    /// [`warp_object`](Self::warp_object) for an object whose faces may have layers behind
    /// the first: warps the first layers of the faces `which` (indices into `faces`), then
    /// each `(face, texture)` of `behind` (a layer behind the first of face `faces[face]`),
    /// in parallel; the results come in that order. `next[k]` is face `k`'s layer right
    /// behind its first, if any (shorter than `faces` means none beyond): a first layer draws
    /// no skin where it covers a corner of the torn cell (the surface behind the tear is
    /// there). A layer behind is warped on its face's frame, without skins.
    pub fn warp_layers(
        &mut self,
        faces: &[(&FaceFrame, &ReliefTexture)],
        next: &[Option<&ReliefTexture>],
        which: &[usize],
        behind: &[(usize, &ReliefTexture)],
        eye: DVec3,
        variant: Variant,
    ) -> impl ExactSizeIterator<Item = Result<&WarpedFace, Skip>> + '_ {
        let n = which.len() + behind.len();
        self.run_slots(n, eye, variant, |k| {
            if k < which.len() {
                let own = which[k];
                faces.get(own).map(|&(frame, tex)| {
                    let cx = Context {
                        faces,
                        own,
                        behind: next.get(own).copied().flatten(),
                    };
                    (frame, tex, cx)
                })
            } else {
                // A layer behind draws no skins: no carving context.
                let (own, tex) = behind[k - which.len()];
                Some((faces.get(own)?.0, tex, Context::NONE))
            }
        });
        self.results(n)
    }

    /// Run `n` warps in parallel, warp `k` into slot `k` with the face, texture and context
    /// `job(k)` gives (`None`: no such face, [`Skip::SizeMismatch`]).
    fn run_slots<'a>(
        &mut self,
        n: usize,
        eye: DVec3,
        variant: Variant,
        job: impl Fn(usize) -> Option<(&'a FaceFrame, &'a ReliefTexture, Context<'a>)> + Sync,
    ) {
        while self.slots.len() < n {
            self.slots.push(Slot::new());
        }
        let options = self.options;
        let eye = eye.extend(1.0);
        self.slots[..n].par_iter_mut().enumerate().for_each(|(k, slot)| {
            slot.result = match job(k) {
                Some((frame, tex, cx)) => run(slot, frame, tex, eye, variant, &options, cx),
                None => Err(Skip::SizeMismatch),
            };
        });
    }

    /// The results of the first `n` slots.
    fn results(&self, n: usize) -> impl ExactSizeIterator<Item = Result<&WarpedFace, Skip>> + '_ {
        self.slots[..n].iter().map(|s| s.result.map(|_| &s.out))
    }
}

/// Bounding box and depth range of the covered texels (parallel over rows; min/max make
/// the result independent of the split).
fn coverage(tex: &ReliefTexture) -> Option<Coverage> {
    let w = tex.width as usize;
    if w == 0 || tex.height == 0 {
        return None;
    }
    tex.color
        .par_chunks(w)
        .zip(tex.normal_depth.par_chunks(w))
        .enumerate()
        .with_min_len(8)
        .map(|(r, (c, nd))| {
            row_coverage(c, nd).map(|(c0, c1, s_lo, s_hi)| Coverage {
                c0,
                c1,
                r0: r as u32,
                r1: r as u32,
                s_lo,
                s_hi,
            })
        })
        .reduce(
            || None,
            |a, b| match (a, b) {
                (Some(a), Some(b)) => Some(a.merge(b)),
                (a, None) => a,
                (None, b) => b,
            },
        )
}

/// The faces of the object a face belongs to, and which of them it is: the carving
/// context of skins (empty: no skins, as for a layer behind); the face's layer 1 (the one
/// right behind the first), which suppresses skins where it covers.
#[derive(Clone, Copy)]
struct Context<'a> {
    faces: &'a [(&'a FaceFrame, &'a ReliefTexture)],
    own: usize,
    behind: Option<&'a ReliefTexture>,
}

impl Context<'_> {
    const NONE: Context<'static> = Context {
        faces: &[],
        own: 0,
        behind: None,
    };
}

fn run(
    slot: &mut Slot,
    frame: &FaceFrame,
    tex: &ReliefTexture,
    eye: DVec4,
    variant: Variant,
    opt: &WarpOptions,
    cx: Context<'_>,
) -> Result<(), Skip> {
    let n = frame.width as usize * frame.height as usize;
    if tex.width != frame.width || tex.height != frame.height || tex.color.len() != n || tex.normal_depth.len() != n {
        return Err(Skip::SizeMismatch);
    }
    match Coefficients::from_homogeneous(frame, eye) {
        Ok(c) => {
            slot.out.plane_depth = 0.0;
            slot.out.frame = *frame;
            warp(slot, frame, tex, c, variant, opt, cx)
        }
        Err(skip) => {
            let Some(s_p) = opt.inner_planes.then(|| inner::plane_depth(frame, tex, eye)).flatten() else {
                return Err(skip);
            };
            let inset = inner::inset_frame(frame, s_p);
            let c = Coefficients::from_homogeneous(&inset, eye).map_err(|_| skip)?;
            let mut inner = std::mem::replace(&mut slot.inner, ReliefTexture::empty(0, 0));
            inner::inset_texture(tex, s_p, &mut inner);
            slot.out.plane_depth = s_p as f64;
            slot.out.frame = inset;
            let r = warp(slot, &inset, &inner, c, variant, opt, cx);
            slot.inner = inner;
            r
        }
    }
}

/// Warp `tex` on `frame` (the face's, or an inset one) with coefficients `c` into `slot.out`.
fn warp(
    slot: &mut Slot,
    frame: &FaceFrame,
    tex: &ReliefTexture,
    c: Coefficients,
    variant: Variant,
    opt: &WarpOptions,
    cx: Context<'_>,
) -> Result<(), Skip> {
    let cov = coverage(tex);
    let feather = opt.feather_edges && matches!(variant, Variant::OnePass | Variant::Reference);
    let place = Placement::new(&c, frame.width, frame.height, cov, if feather { 1 } else { 0 });
    let track = opt.track_source;
    let out = &mut slot.out;
    out.face = frame.face;
    out.variant = variant;
    out.coefficients = c;
    out.origin_u = place.u.origin;
    out.origin_v = place.v.origin;
    out.width = place.u.extent();
    out.height = place.v.extent();
    out.target_width = place.u.texels as u32;
    out.target_height = place.v.texels as u32;
    let (tw, th) = (place.u.texels, place.v.texels);
    if place.is_empty() {
        out.plane.resize(0, 0, track);
        return Ok(());
    }
    let extent = frame.depth_extent();
    let tear = |step: f64| {
        let t = opt.tear_slope * step / extent;
        if t.is_finite() {
            t.min(2.0) as f32
        } else {
            2.0
        }
    };
    let (tear_u, tear_v) = (tear(frame.a.length()), tear(frame.b.length()));
    let depth_texels = |step: f64| {
        let r = extent / step;
        if r.is_finite() {
            r.min(1e6) as f32
        } else {
            0.0
        }
    };
    let joins = Joins {
        tear_u,
        tear_v,
        depth_u: depth_texels(frame.a.length()),
        depth_v: depth_texels(frame.b.length()),
        sine2: (opt.join_sine * opt.join_sine).min(1.0) as f32,
    };
    let (mu, mv) = (split(&c, true, frame.width as usize), split(&c, false, frame.height as usize));
    let pu = AxisMap::new(&c, true, &place.u);
    let pv = AxisMap::new(&c, false, &place.v);
    let src = SrcPlane {
        w: tex.width as usize,
        h: tex.height as usize,
        color: &tex.color,
        nd: &tex.normal_depth,
        uv: None,
        aux: None,
    };
    match variant {
        Variant::TwoPass | Variant::Asymmetric | Variant::Compensated => {
            let h_first = match variant {
                // Less parallax first: compare how far the deepest covered depth moves the
                // face centre along each axis.
                Variant::Asymmetric => {
                    let s = cov.map_or(1.0, |k| k.s_hi as f64);
                    let (uc, vc) = (0.5 * frame.width as f64, 0.5 * frame.height as f64);
                    (c.warp_u(uc, s) - uc).abs() <= (c.warp_v(vc, s) - vc).abs()
                }
                _ => true,
            };
            let exact = variant == Variant::Compensated;
            if opt.lut {
                slot.lut_u.rebuild(&pu);
                slot.lut_v.rebuild(&pv);
                let (lu, lv) = (&slot.lut_u, &slot.lut_v);
                dispatch(
                    src,
                    (&mut slot.inter, &mut slot.scratch),
                    &mut out.plane,
                    (tw, th),
                    lu,
                    lv,
                    (tear_u, tear_v),
                    (mu, mv),
                    h_first,
                    exact,
                    track,
                );
            } else {
                dispatch(
                    src,
                    (&mut slot.inter, &mut slot.scratch),
                    &mut out.plane,
                    (tw, th),
                    &pu,
                    &pv,
                    (tear_u, tear_v),
                    (mu, mv),
                    h_first,
                    exact,
                    track,
                );
            }
        }
        Variant::OnePass => {
            let skins = (opt.skins && !cx.faces.is_empty()).then(|| {
                let carve = opt.carve_skins;
                let others = cx
                    .faces
                    .iter()
                    .enumerate()
                    .filter(move |&(k, _)| carve && k != cx.own)
                    .map(|(_, &(g, t))| (g, t));
                Skins::new(frame, c.k3, others, cx.behind)
            });
            let skins = skins.as_ref();
            one_pass::positions(tex, &pu, &pv, feather, &mut slot.pos, &mut slot.prep);
            let depths = cov.map_or((0.0, 1.0), |k| (k.s_lo, k.s_hi));
            one_pass::column_reach(&pu, frame.width as usize, depths, &mut slot.reach);
            out.plane.resize(tw, th, track);
            one_pass::clear(&mut out.plane);
            let epi = c.epipole();
            let xe = epi.map(|e| pu.pos(e.x as f32, 0.0));
            let ye = epi.map(|e| pv.pos(e.y as f32, 0.0));
            let dst = out.plane.shared();
            if track {
                OnePass::<true> {
                    tex,
                    pos: &slot.pos,
                    prep: &slot.prep,
                    reach: &slot.reach,
                    dst,
                    tw,
                    th,
                    joins,
                    skins,
                }
                .run((mu, mv), (xe, ye));
            } else {
                OnePass::<false> {
                    tex,
                    pos: &slot.pos,
                    prep: &slot.prep,
                    reach: &slot.reach,
                    dst,
                    tw,
                    th,
                    joins,
                    skins,
                }
                .run((mu, mv), (xe, ye));
            }
        }
        Variant::Reference => {
            out.plane.resize(tw, th, track);
            one_pass::clear(&mut out.plane);
            Reference {
                frame,
                tex,
                c: &c,
                place,
                joins,
                feather,
                track,
            }
            .run(&mut out.plane, &mut slot.zbuf);
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn dispatch<P: PosFn>(
    src: SrcPlane<'_>,
    (inter, scratch): (&mut Plane, &mut Scratch),
    dst: &mut Plane,
    size: (usize, usize),
    pu: &P,
    pv: &P,
    (tear_u, tear_v): (f32, f32),
    (mu, mv): (usize, usize),
    h_first: bool,
    exact: bool,
    track: bool,
) {
    let pass_u = Pass {
        pos: pu,
        tear: tear_u,
        tear_across: tear_v,
        split: mu,
    };
    let pass_v = Pass {
        pos: pv,
        tear: tear_v,
        tear_across: tear_u,
        split: mv,
    };
    two_pass(src, inter, dst, scratch, size, pass_u, pass_v, h_first, exact, track);
}
