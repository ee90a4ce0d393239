//! Every WGSL file of this crate, assembled as at runtime, validated by naga on the CPU.

use voxlight_lightvol::{Unshadowed, Visibility, FORWARD_WGSL, SPLAT_WGSL, TONEMAP_WGSL};
use voxlight_voxel::with_common;

#[test]
fn lightvol_shaders_validate() {
    let splat = with_common(&format!("{SPLAT_WGSL}\n{}", Unshadowed.wgsl()));
    for (name, src) in [
        ("splat.wgsl", splat),
        ("forward.wgsl", with_common(FORWARD_WGSL)),
        ("tonemap.wgsl", TONEMAP_WGSL.to_string()),
    ] {
        voxlight_graph::validate_wgsl(name, &src).unwrap_or_else(|e| panic!("{e}"));
    }
}
