//! Every WGSL file of this crate validated by naga on the CPU.

#[test]
fn pyramid_shaders_validate() {
    for (name, src) in [
        ("unswizzle.wgsl", voxlight_pyramid::UNSWIZZLE_WGSL),
        ("level0.wgsl", voxlight_pyramid::LEVEL0_WGSL),
        ("downsample.wgsl", voxlight_pyramid::DOWNSAMPLE_WGSL),
    ] {
        voxlight_graph::validate_wgsl(name, src).unwrap_or_else(|e| panic!("{e}"));
    }
}
