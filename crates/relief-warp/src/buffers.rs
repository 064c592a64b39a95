//! Image buffers reused frame to frame, and the writer that lets disjoint lines or
//! rectangles of one image be written from several threads.

use std::marker::PhantomData;

/// What an empty target texel holds: no coverage, flat normal, depth 1 (as in relief-core).
pub(crate) const EMPTY_COLOR: [u8; 4] = [0; 4];
pub(crate) const EMPTY_ND: [f32; 4] = [0.0, 0.0, 1.0, 1.0];

/// A row-major image of colour, normal-depth and (when tracked) source coordinates.
#[derive(Clone, Debug, Default)]
pub(crate) struct Plane {
    pub w: usize,
    pub h: usize,
    pub color: Vec<[u8; 4]>,
    pub nd: Vec<[f32; 4]>,
    pub uv: Vec<[f32; 2]>,
    /// Intermediate images only: the source coordinate along the first pass's axis.
    pub aux: Vec<f32>,
}

/// Grow without shrinking capacity: after the largest frame is seen, no more allocation.
fn fit<T: Copy>(v: &mut Vec<T>, n: usize, fill: T) {
    if n > v.capacity() {
        v.reserve_exact(n + n / 4 - v.len());
    }
    v.resize(n, fill);
}

impl Plane {
    /// Set the size; contents are unspecified until the passes clear what they write.
    pub fn resize(&mut self, w: usize, h: usize, track: bool) {
        let n = w * h;
        self.w = w;
        self.h = h;
        fit(&mut self.color, n, EMPTY_COLOR);
        fit(&mut self.nd, n, EMPTY_ND);
        fit(&mut self.uv, if track { n } else { 0 }, [0.0; 2]);
    }

    /// Like `resize`, for an intermediate image that also carries `aux`.
    pub fn resize_intermediate(&mut self, w: usize, h: usize, track: bool) {
        self.resize(w, h, track);
        fit(&mut self.aux, w * h, 0.0);
    }

    pub fn shared(&mut self) -> SharedPlane<'_> {
        SharedPlane {
            len: self.w * self.h,
            color: self.color.as_mut_ptr(),
            nd: self.nd.as_mut_ptr(),
            uv: self.uv.as_mut_ptr(),
            aux: self.aux.as_mut_ptr(),
            track: !self.uv.is_empty(),
            has_aux: self.aux.len() == self.w * self.h && !self.aux.is_empty(),
            _life: PhantomData,
        }
    }

    pub fn src(&self) -> SrcPlane<'_> {
        SrcPlane {
            w: self.w,
            h: self.h,
            color: &self.color,
            nd: &self.nd,
            uv: if self.uv.is_empty() { None } else { Some(&self.uv) },
            aux: if self.aux.is_empty() { None } else { Some(&self.aux) },
        }
    }
}

/// A read-only image: the source texture or an intermediate one. `uv: None` means the
/// source coordinates are implicit (texel centres), as for the relief texture itself.
#[derive(Clone, Copy)]
pub(crate) struct SrcPlane<'a> {
    pub w: usize,
    pub h: usize,
    pub color: &'a [[u8; 4]],
    pub nd: &'a [[f32; 4]],
    pub uv: Option<&'a [[f32; 2]]>,
    pub aux: Option<&'a [f32]>,
}

/// A mutable image shared by threads that write disjoint texels.
#[derive(Clone, Copy)]
pub(crate) struct SharedPlane<'a> {
    len: usize,
    color: *mut [u8; 4],
    nd: *mut [f32; 4],
    uv: *mut [f32; 2],
    aux: *mut f32,
    track: bool,
    has_aux: bool,
    _life: PhantomData<&'a mut Plane>,
}

// SAFETY: the pointers come from a `&mut Plane` that outlives `'a`; `put`'s contract makes
// concurrent writes go to distinct texels.
unsafe impl Send for SharedPlane<'_> {}
unsafe impl Sync for SharedPlane<'_> {}

impl SharedPlane<'_> {
    /// Coverage (colour alpha) of one texel.
    ///
    /// # Safety
    /// As [`SharedPlane::put`]: no other thread writes texel `idx` concurrently.
    #[inline(always)]
    pub unsafe fn alpha(&self, idx: usize) -> u8 {
        assert!(idx < self.len, "target index out of bounds");
        // SAFETY: in bounds (checked above); not written concurrently by the contract.
        unsafe { (*self.color.add(idx))[3] }
    }

    /// Write one texel. The index is bounds-checked (a panic, never a stray write).
    ///
    /// # Safety
    /// No other thread reads or writes texel `idx` concurrently: each caller owns whole
    /// lines (two-pass) or a rectangle (one-pass quadrants) of the image.
    #[inline(always)]
    pub unsafe fn put(&self, idx: usize, color: u32, nd: [f32; 4], uv: [f32; 2]) {
        assert!(idx < self.len, "target index out of bounds");
        // SAFETY: in bounds (checked above); exclusive by the caller's contract.
        unsafe {
            *self.color.add(idx) = color.to_le_bytes();
            *self.nd.add(idx) = nd;
            if self.track {
                *self.uv.add(idx) = uv;
            }
        }
    }

    /// Whether every texel `base + c·stride`, `c < n`, is in bounds (and, with `aux`, has an
    /// auxiliary channel): checked once per line so that the per-texel writes need not be.
    pub fn holds_run(&self, base: usize, stride: usize, n: usize, aux: bool, track: bool) -> bool {
        let last = if n == 0 {
            Some(base)
        } else {
            (n - 1).checked_mul(stride).and_then(|o| o.checked_add(base))
        };
        (n == 0 || last.is_some_and(|l| l < self.len)) && (!aux || self.has_aux) && (!track || self.track)
    }

    /// Write one texel (with its auxiliary channel when `aux` is given) without bounds checks.
    ///
    /// # Safety
    /// `idx` lies in a run accepted by [`SharedPlane::holds_run`] (with `aux`/`track` as used
    /// here), and the contract of [`SharedPlane::put`] holds.
    #[inline(always)]
    pub unsafe fn put_unchecked<const TRACK: bool>(&self, idx: usize, color: u32, nd: [f32; 4], uv: [f32; 2], aux: Option<f32>) {
        debug_assert!(idx < self.len);
        // SAFETY: in bounds and exclusive by the caller's contract.
        unsafe {
            *self.color.add(idx) = color.to_le_bytes();
            *self.nd.add(idx) = nd;
            if TRACK {
                *self.uv.add(idx) = uv;
            }
            if let Some(a) = aux {
                *self.aux.add(idx) = a;
            }
        }
    }

    pub fn has_aux(&self) -> bool {
        self.has_aux
    }

    /// Clear `len` consecutive texels from `idx`: coverage always, normal-depth with `nd`,
    /// source coordinates with `uv` (when tracked).
    ///
    /// # Safety
    /// As for [`SharedPlane::put`], for every texel of the run.
    #[inline(always)]
    pub unsafe fn clear_run(&self, idx: usize, len: usize, nd: bool, uv: bool) {
        assert!(
            idx.checked_add(len).is_some_and(|end| end <= self.len),
            "target index out of bounds"
        );
        // SAFETY: in bounds (checked above); exclusive by the caller's contract.
        unsafe {
            std::slice::from_raw_parts_mut(self.color.add(idx), len).fill(EMPTY_COLOR);
            if nd {
                std::slice::from_raw_parts_mut(self.nd.add(idx), len).fill(EMPTY_ND);
            }
            if uv && self.track {
                std::slice::from_raw_parts_mut(self.uv.add(idx), len).fill([0.0; 2]);
            }
        }
    }
}
