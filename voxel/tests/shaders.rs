//! Every WGSL file of this crate, assembled as at runtime, validated by naga on the CPU.

#[test]
fn voxelize_shader_validates() {
    voxlight_graph::validate_wgsl(
        "voxelize.wgsl",
        &voxlight_voxel::with_common(voxlight_voxel::VOXELIZE_WGSL),
    )
    .unwrap_or_else(|e| panic!("{e}"));
}
