//! Every WGSL file of this crate, assembled as at runtime, validated by naga on the CPU.

use voxlight_lightvol::{
    forward_source, gloop_source, particles_source, splat_source, Unshadowed, BLOOM_WGSL, DOF_WGSL,
    FOG_WGSL, MLAA_WGSL, MOTION_BLUR_WGSL, PARTICLE_VOLUME_WGSL, SPLIT_WGSL, TONEMAP_WGSL,
};
use voxlight_voxel::with_common;

#[test]
fn lightvol_shaders_validate() {
    // the splat through the function the node itself compiles
    let splat = splat_source(&Unshadowed, false);
    for (name, src) in [
        ("splat.wgsl", splat),
        (
            "splat.wgsl with particle shadows",
            splat_source(&Unshadowed, true),
        ),
        ("particle_volume.wgsl", with_common(PARTICLE_VOLUME_WGSL)),
        ("forward.wgsl + ao.wgsl", forward_source(true, false)),
        ("forward.wgsl + ao_off.wgsl", forward_source(false, false)),
        (
            "forward.wgsl + ao.wgsl + skylight.wgsl",
            forward_source(true, true),
        ),
        (
            "forward.wgsl + ao_off.wgsl + skylight.wgsl",
            forward_source(false, true),
        ),
        ("fog.wgsl", with_common(FOG_WGSL)),
        ("gloop.wgsl", gloop_source()),
        ("tonemap.wgsl", TONEMAP_WGSL.to_string()),
        ("dof.wgsl", DOF_WGSL.to_string()),
        ("split.wgsl", SPLIT_WGSL.to_string()),
        ("motion_blur.wgsl", MOTION_BLUR_WGSL.to_string()),
        ("bloom.wgsl", BLOOM_WGSL.to_string()),
        ("mlaa.wgsl", MLAA_WGSL.to_string()),
        ("particles.wgsl + soft Z", particles_source(true)),
        ("particles.wgsl, soft Z off", particles_source(false)),
    ] {
        voxlight_graph::validate_wgsl(name, &src).unwrap_or_else(|e| panic!("{e}"));
    }
}
