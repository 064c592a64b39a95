//! The [`Warper`] and its slots: one slot of scratch buffers and output per face warped at
//! once, kept from frame to frame so a frame allocates nothing once warmed up; the public
//! entry points ([`Warper::warp`], [`Warper::warp_faces`], [`Warper::warp_object`],
//! [`Warper::warp_layers`]) that fill them, in parallel, and hand out the results.
//!
//! This file owns which slot a face gets and the carving context ([`Context`]) it is
//! warped with. Choosing the plane is [`super::plane`]'s; the warp itself is
//! [`super::warp`]'s.

use glam::{DVec3, DVec4};
use rayon::prelude::*;
use relief_core::{FaceFrame, ReliefTexture};

use super::plane;
use super::{WarpOptions, WarpPlan, WarpedFace};
use crate::buffers::Plane;
use crate::coefficients::Skip;
use crate::map::Lut;
use crate::one_pass;
use crate::two_pass::Scratch;
use crate::variant::Variant;

/// Per-face scratch and output.
#[derive(Clone, Debug)]
pub(super) struct Slot {
    pub(super) inter: Plane,
    pub(super) scratch: Scratch,
    pub(super) pos: Vec<[f32; 2]>,
    pub(super) prep: Vec<one_pass::Prep>,
    pub(super) reach: Vec<[f32; 2]>,
    pub(super) spans: Vec<[i32; 2]>,
    pub(super) zbuf: Vec<f32>,
    pub(super) lut_u: Lut,
    pub(super) lut_v: Lut,
    /// The face's texture seen from an inner plane (`inner::inset_texture`).
    pub(super) inner: ReliefTexture,
    pub(super) out: WarpedFace,
    pub(super) result: Result<(), Skip>,
    /// The last plan made in this slot ([`Warper::plan_layers`]), and whether its plane is
    /// an inner one (its texture is then `inner`).
    pub(super) plan: Option<WarpPlan>,
    pub(super) plan_inner: bool,
}

impl Slot {
    fn new() -> Slot {
        Slot {
            inter: Plane::default(),
            scratch: Scratch::default(),
            pos: Vec::new(),
            prep: Vec::new(),
            reach: Vec::new(),
            spans: Vec::new(),
            zbuf: Vec::new(),
            lut_u: Lut::default(),
            lut_v: Lut::default(),
            inner: ReliefTexture::empty(0, 0),
            out: WarpedFace::new(),
            result: Err(Skip::EdgeOn),
            plan: None,
            plan_inner: false,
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
        slot.result = plane::run(slot, frame, tex, eye, variant, &options, Context::NONE);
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
        self.run_slots(faces.len(), eye, Some(variant), |k| Some((faces[k].0, faces[k].1, Context::NONE)));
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
        self.run_slots(n, eye, Some(variant), Self::layer_job(faces, next, which, behind));
        self.results(n)
    }

    /// The plans of the one-pass warps [`warp_layers`](Self::warp_layers) would make (the
    /// same faces, layers, plane choice and placement), for a warp run elsewhere
    /// (relief-render's GPU pass); nothing is warped. Each result is the plan and, when its
    /// plane is an inner one, the inset texture to warp in place of the input (texels
    /// shallower than the plane lose their coverage, the others' depths run from it).
    pub fn plan_layers(
        &mut self,
        faces: &[(&FaceFrame, &ReliefTexture)],
        which: &[usize],
        behind: &[(usize, &ReliefTexture)],
        eye: DVec3,
    ) -> impl ExactSizeIterator<Item = Result<(&WarpPlan, Option<&ReliefTexture>), Skip>> + '_ {
        let n = which.len() + behind.len();
        self.run_slots(n, eye, None, Self::layer_job(faces, &[], which, behind));
        self.slots[..n].iter().map(|s| {
            s.result?;
            let plan = s.plan.as_ref().expect("a plan is made whenever the result is Ok");
            Ok((plan, s.plan_inner.then_some(&s.inner)))
        })
    }

    /// Job `k` of [`warp_layers`](Self::warp_layers): a first layer of `which`, then the
    /// layers `behind`.
    fn layer_job<'a>(
        faces: &'a [(&'a FaceFrame, &'a ReliefTexture)],
        next: &'a [Option<&'a ReliefTexture>],
        which: &'a [usize],
        behind: &'a [(usize, &'a ReliefTexture)],
    ) -> impl Fn(usize) -> Option<(&'a FaceFrame, &'a ReliefTexture, Context<'a>)> + Sync + 'a {
        move |k| {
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
        }
    }

    /// Run `n` warps (or, with no variant, plans) in parallel, job `k` in slot `k` with the
    /// face, texture and context `job(k)` gives (`None`: no such face, [`Skip::SizeMismatch`]).
    fn run_slots<'a>(
        &mut self,
        n: usize,
        eye: DVec3,
        variant: Option<Variant>,
        job: impl Fn(usize) -> Option<(&'a FaceFrame, &'a ReliefTexture, Context<'a>)> + Sync,
    ) {
        while self.slots.len() < n {
            self.slots.push(Slot::new());
        }
        let options = self.options;
        let eye = eye.extend(1.0);
        self.slots[..n].par_iter_mut().enumerate().for_each(|(k, slot)| {
            slot.result = match job(k) {
                Some((frame, tex, cx)) => match variant {
                    Some(variant) => plane::run(slot, frame, tex, eye, variant, &options, cx),
                    None => plane::plan(slot, frame, tex, eye, &options, cx).map(|inner| slot.plan_inner = inner),
                },
                None => Err(Skip::SizeMismatch),
            };
        });
    }

    /// The results of the first `n` slots.
    fn results(&self, n: usize) -> impl ExactSizeIterator<Item = Result<&WarpedFace, Skip>> + '_ {
        self.slots[..n].iter().map(|s| s.result.map(|_| &s.out))
    }
}

/// The faces of the object a face belongs to, and which of them it is: the carving
/// context of skins (empty: no skins, as for a layer behind); the face's layer 1 (the one
/// right behind the first), which suppresses skins where it covers.
#[derive(Clone, Copy)]
pub(super) struct Context<'a> {
    pub(super) faces: &'a [(&'a FaceFrame, &'a ReliefTexture)],
    pub(super) own: usize,
    pub(super) behind: Option<&'a ReliefTexture>,
}

impl Context<'_> {
    pub(super) const NONE: Context<'static> = Context {
        faces: &[],
        own: 0,
        behind: None,
    };
}
