//! The gather, assembled into the splat shader as at runtime, validated by naga.

#[test]
fn gather_shader_validates() {
    // the source the splat node compiles with the gather as its visibility term
    let src = voxlight_lightvol::splat_source(&voxlight_shadow::Gather::default());
    assert!(src.contains(voxlight_shadow::GATHER_WGSL));
    voxlight_graph::validate_wgsl("splat.wgsl + gather.wgsl", &src)
        .unwrap_or_else(|e| panic!("{e}"));
}
