//! Per-node GPU times on a real device: every node of the frame gets a time, and the
//! frame's GPU time lies within the wall-clock time from submit to completion. How
//! timestamps become node times (from the previous node's end to the node's own, the
//! lavapipe case where both stamps of a pass come at its end, nodes that record
//! nothing) is unit-tested with made-up ticks in `graph/src/timing.rs`.

#[test]
fn every_node_is_timed_within_the_frames_wall_clock() {
    let gpu = voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    assert!(
        gpu.timestamps,
        "adapter {} has no timestamp queries (wgpu's TIMESTAMP_QUERY); \
         run this on Mesa's lavapipe (mesa-vulkan-drivers) or a GPU that has them",
        gpu.describe()
    );
    let scene = voxlight::scene::Scene::builtin("cornell").unwrap();
    let (w, h) = (64, 36);
    let mut g = voxlight::standard_graph(&scene, w, h).unwrap();
    voxlight::apply_settings(
        &mut g,
        &["voxelize.width=64".into(), "voxelize.height=36".into()],
    )
    .unwrap();
    let mut r = voxlight::Renderer::new(gpu, g, [w, h]).unwrap();
    for frame in 0..3 {
        let t = r.frame().unwrap();
        let labels: Vec<&str> = t.nodes.iter().map(|n| n.label.as_str()).collect();
        assert_eq!(labels, voxlight::STANDARD_NODES);
        let total = t.gpu_ms.expect("the frame's GPU time");
        let nodes: Vec<f64> = t
            .nodes
            .iter()
            .map(|n| n.gpu_ms.expect("a node's time"))
            .collect();
        println!(
            "frame {frame}: nodes {nodes:.3?} ms, frame {total:.4} ms on the GPU, {:.4} ms wall",
            t.wall_ms
        );
        assert!(
            nodes.iter().all(|m| m.is_finite() && *m >= 0.0),
            "{nodes:?}"
        );
        // the GPU's work happens between the submit and the wait's return; the 1% and
        // 0.05 ms allow for the two clocks' rates and the timestamp period's rounding
        assert!(
            total.is_finite() && total > 0.0 && total <= t.wall_ms * 1.01 + 0.05,
            "the frame took {total} ms on the GPU but {} ms from submit to completion",
            t.wall_ms
        );
    }
}
