//! Every WGSL file of this crate validated by naga on the CPU, in both storage formats.

#[test]
fn pyramid_shaders_validate() {
    for (name, src) in [
        ("unswizzle.wgsl", voxlight_pyramid::UNSWIZZLE_WGSL),
        ("level0.wgsl", voxlight_pyramid::LEVEL0_WGSL),
        ("downsample.wgsl", voxlight_pyramid::DOWNSAMPLE_WGSL),
    ] {
        voxlight_graph::validate_wgsl(name, src).unwrap_or_else(|e| panic!("{e}"));
        // and as built for `format = rgba16float` (the fallback without
        // FLOAT32_FILTERABLE), which swaps the storage format
        assert!(src.contains("r32float"), "{name} names no storage format");
        let half = src.replace("r32float", "rgba16float");
        voxlight_graph::validate_wgsl(&format!("{name} (rgba16float)"), &half)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}
