//! Every variant against the exact 3-D reference, per shape and view class.

mod common;

use common::*;
use relief_core::Face;
use relief_warp::{Variant, WarpOptions, Warper};

fn tracked() -> Warper {
    Warper::with_options(WarpOptions { track_source: true, ..WarpOptions::default() })
}

#[test]
fn print_metrics() {
    let bbox = test_box(128, 0.3);
    let frame = bbox.frame(Face::PosZ);
    let mut rw = tracked();
    let mut vw = tracked();
    for shape_kind in SHAPES {
        let tex = shape(&frame, shape_kind);
        for view in VIEWS {
            let e = eye(&frame, view);
            let r = rw.warp(&frame, &tex, e, Variant::Reference).unwrap();
            for v in Variant::ALL {
                let w = vw.warp(&frame, &tex, e, v).unwrap();
                let d = diff(r, w, frame.depth_extent() / frame.a.length());
                println!("{shape_kind:?} {view:?} {v}: {d:?} tw {}x{}", w.target_width, w.target_height);
            }
        }
    }
}
