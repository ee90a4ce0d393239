//! The gather, assembled into the splat shader as at runtime, validated by naga.

#[test]
fn gather_shader_validates() {
    let src = voxlight_voxel::with_common(&format!(
        "{}\n{}",
        voxlight_lightvol::SPLAT_WGSL,
        voxlight_shadow::GATHER_WGSL
    ));
    voxlight_graph::validate_wgsl("splat.wgsl + gather.wgsl", &src)
        .unwrap_or_else(|e| panic!("{e}"));
}
