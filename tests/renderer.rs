//! The standard frame's plan and the `Renderer` API: the pyramid builds only the
//! levels its readers sample, and a size that is not the graph's output size, or a
//! fog node built for another size than the forward pass, is a typed error before
//! anything is compiled, not a garbled image.

#[test]
fn the_pyramid_has_as_many_levels_as_its_readers_sample() {
    let scene = voxlight::scene::Scene::builtin("single_box").unwrap();
    let levels = |settings: &[&str]| {
        let mut g = voxlight::standard_graph(&scene, 64, 36).unwrap();
        let settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
        voxlight::apply_settings(&mut g, &settings).unwrap();
        g.plan(&[voxlight::OUTPUT.name()]).unwrap().mips["pyramid"]
    };
    // the gather samples level 0; the AO is off and the sky culled
    assert_eq!(levels(&[]), 1);
    assert_eq!(levels(&["shadow.level=0.5"]), 2);
    assert_eq!(levels(&["shadow.technique=smear", "shadow.level=2"]), 3);
    assert_eq!(levels(&["forward.skylight=true", "sky.level=1"]), 2);
    // the AO reads levels 0, 0, 1 and 2
    assert_eq!(levels(&["forward.ao_strength=0.5"]), 3);
    assert_eq!(levels(&["shadow.technique=unshadowed"]), 1);
}

#[test]
fn a_size_other_than_the_outputs_is_refused() {
    let gpu = voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = voxlight::scene::Scene::builtin("single_box").unwrap();
    let g = voxlight::standard_graph(&scene, 64, 36).unwrap();
    match voxlight::Renderer::new(gpu, g, [32, 18]) {
        Err(voxlight::Error::Arg { name, reason }) => {
            assert_eq!(name, "size");
            assert!(
                reason.contains("64x36") && reason.contains("32x18"),
                "{reason}"
            );
        }
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("accepted a 32x18 size for a 64x36 output"),
    }
}

#[test]
fn setting_a_culled_nodes_parameter_after_compiling_says_it_was_culled() {
    let gpu = voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = voxlight::scene::Scene::builtin("single_box").unwrap();
    let g = voxlight::standard_graph(&scene, 64, 36).unwrap();
    let mut cg = g
        .compile(&gpu, &[voxlight::OUTPUT.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    // the sky sweep runs only when the forward pass reads it
    match cg.set_param("sky.spread", "1") {
        Err(voxlight::graph::ParamError::InvalidValue { key, reason, .. }) => {
            assert_eq!(key, "sky.spread");
            assert!(reason.contains("`sky` was culled"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    // a running node's key still sets
    cg.set_param("shadow.strength", "0.5").unwrap();
}

#[test]
fn a_fog_node_of_another_size_than_the_forward_pass_is_refused_at_plan() {
    let scene = voxlight::scene::Scene::builtin("fog").unwrap();
    let mut g = voxlight::standard_graph(&scene, 64, 36).unwrap();
    g.replace("fog", voxlight::lightvol::FogNode::new(&scene, 32, 18))
        .unwrap();
    let e = g.plan(&[voxlight::OUTPUT.name()]).unwrap_err();
    assert!(
        matches!(&e, voxlight::graph::GraphError::SizeMismatch { reader, writer, needs: [32, 18, 1], size: [64, 36, 1], .. }
            if reader == "fog" && writer == "forward"),
        "{e}"
    );
}
