//! The `Renderer` API: a size that is not the graph's output size is a typed error
//! before anything is compiled, not a garbled image.

#[test]
fn a_size_other_than_the_outputs_is_refused() {
    let gpu = voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = voxlight::scene::Scene::builtin("single_box").unwrap();
    let g = voxlight::standard_graph(&scene, 64, 36).unwrap();
    match voxlight::Renderer::new(gpu, g, [32, 18]) {
        Err(voxlight::Error::Arg { name, reason }) => {
            assert_eq!(name, "size");
            assert!(reason.contains("64x36") && reason.contains("32x18"), "{reason}");
        }
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("accepted a 32x18 size for a 64x36 output"),
    }
}
