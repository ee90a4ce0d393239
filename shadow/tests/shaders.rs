//! The shadow techniques' WGSL, assembled as at runtime, validated by naga.

#[test]
fn gather_shader_validates() {
    // the source the splat node compiles with the gather as its visibility term
    for particles in [false, true] {
        let src = voxlight_lightvol::splat_source(&voxlight_shadow::Gather::default(), particles);
        assert!(src.contains(voxlight_shadow::GATHER_WGSL));
        voxlight_graph::validate_wgsl("splat.wgsl + gather.wgsl", &src)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn smear_shaders_validate() {
    // the propagation passes, with the shared voxel helpers as the node compiles them
    let passes = voxlight_voxel::with_common(voxlight_shadow::SMEAR_WGSL);
    voxlight_graph::validate_wgsl("smear.wgsl", &passes).unwrap_or_else(|e| panic!("{e}"));
    // the splat with the smear's lookup as its visibility term
    for particles in [false, true] {
        let src = voxlight_lightvol::splat_source(&voxlight_shadow::Smear::default(), particles);
        assert!(src.contains(voxlight_shadow::SMEAR_VIS_WGSL));
        voxlight_graph::validate_wgsl("splat.wgsl + smear_vis.wgsl", &src)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn sky_sweep_shader_validates() {
    let src = voxlight_voxel::with_common(voxlight_shadow::SKY_WGSL);
    voxlight_graph::validate_wgsl("sky.wgsl", &src).unwrap_or_else(|e| panic!("{e}"));
}
