//! Per-node GPU times: each node's time runs from the previous node's end to its own,
//! so on an adapter with timestamp queries the nodes add up to the frame.

#[test]
fn node_times_add_up_to_the_frame() {
    let gpu = voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let timestamps = gpu.timestamps;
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
        assert!(t.wall_ms > 0.0);
        let labels: Vec<&str> = t.nodes.iter().map(|n| n.label.as_str()).collect();
        assert_eq!(
            labels,
            ["scene", "voxelize", "pyramid", "shadow", "forward", "fog", "tonemap"]
        );
        if !timestamps {
            // without timestamp queries there are no GPU times at all
            assert!(t.gpu_ms.is_none() && t.nodes.iter().all(|n| n.gpu_ms.is_none()));
            println!(
                "frame {frame}: no timestamp queries on this adapter; wall {:.2} ms",
                t.wall_ms
            );
            continue;
        }
        let total = t.gpu_ms.expect("the frame's GPU time");
        let nodes: Vec<f64> = t
            .nodes
            .iter()
            .map(|n| n.gpu_ms.expect("a node's time"))
            .collect();
        let sum: f64 = nodes.iter().sum();
        println!("frame {frame}: nodes {nodes:.3?} ms, sum {sum:.4} ms, frame {total:.4} ms");
        assert!(nodes.iter().all(|&m| m >= 0.0), "{nodes:?}");
        assert!(total > 0.0);
        assert!(
            (sum - total).abs() <= 1e-9 * total.max(1.0),
            "nodes add up to {sum} ms, the frame took {total} ms"
        );
        // the shadow node does the frame's heaviest work (23 taps per voxel and light)
        assert!(nodes[3] > 0.0, "the shadow node took no time");
    }
}
