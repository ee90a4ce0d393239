//! Every WGSL file of this crate, assembled as at runtime, validated by naga on the CPU.

#[test]
fn voxelize_shader_validates() {
    voxlight_graph::validate_wgsl(
        "voxelize.wgsl",
        &voxlight_voxel::with_common(voxlight_voxel::VOXELIZE_WGSL),
    )
    .unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn the_shaders_sun_reach_is_the_rust_constant() {
    // the splat, the smear and their CPU versions must march a sun alike
    let line = voxlight_voxel::COMMON_WGSL
        .lines()
        .find(|l| l.starts_with("const SUN_REACH: f32 = "))
        .expect("common.wgsl defines SUN_REACH");
    let value: f32 = line
        .trim_start_matches("const SUN_REACH: f32 = ")
        .trim_end_matches(';')
        .parse()
        .unwrap();
    assert_eq!(value, voxlight_voxel::SUN_REACH);
}
