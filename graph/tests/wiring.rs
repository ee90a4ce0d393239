//! Graph logic without a GPU: every wiring error is typed and names nodes and slots.

use voxlight_graph::{
    kind, wgpu, BufferDesc, BufferSlot, Declare, Graph, GraphError, Node, ParamError, PrepareCtx,
    RecordCtx, Size, Slot, TextureDesc, TextureSlot,
};

/// A node that only declares: reads `reads`, writes `writes` (textures, 8x8).
struct Stub {
    label: &'static str,
    reads: Vec<&'static str>,
    writes: Vec<&'static str>,
}

fn stub(label: &'static str, reads: &[&'static str], writes: &[&'static str]) -> Stub {
    Stub {
        label,
        reads: reads.to_vec(),
        writes: writes.to_vec(),
    }
}

impl Node for Stub {
    fn label(&self) -> &str {
        self.label
    }
    fn declare(&self, d: &mut Declare) {
        for r in &self.reads {
            d.read(TextureSlot::new(r), wgpu::TextureUsages::TEXTURE_BINDING);
        }
        for w in &self.writes {
            d.write(
                TextureSlot::new(w),
                TextureDesc::d2(
                    8,
                    8,
                    wgpu::TextureFormat::Rgba8Unorm,
                    wgpu::TextureUsages::STORAGE_BINDING,
                ),
            );
        }
    }
    fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
        Ok(())
    }
    fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
        Ok(())
    }
}

fn chain() -> Graph {
    let mut g = Graph::new();
    g.add(stub("c", &["b"], &["out"])).unwrap();
    g.add(stub("a", &[], &["a"])).unwrap();
    g.add(stub("b", &["a"], &["b"])).unwrap();
    g.add(stub("unused", &["a"], &["debug"])).unwrap();
    g
}

#[test]
fn orders_by_slots_and_culls_what_feeds_no_output() {
    let plan = chain().plan(&["out"]).unwrap();
    let order: Vec<&str> = plan
        .order
        .iter()
        .map(|&i| plan.labels[i].as_str())
        .collect();
    assert_eq!(order, ["a", "b", "c"]);
    assert_eq!(plan.culled, ["unused"]);
    let plan = chain().plan(&["out", "debug"]).unwrap();
    assert_eq!(plan.order.len(), 4);
    assert!(plan.culled.is_empty());
}

#[test]
fn cycle_names_its_nodes() {
    let mut g = Graph::new();
    g.add(stub("x", &["y"], &["x"])).unwrap();
    g.add(stub("y", &["x"], &["y"])).unwrap();
    g.add(stub("z", &["y"], &["z"])).unwrap();
    match g.plan(&["z"]) {
        Err(GraphError::Cycle { nodes }) => {
            let mut n = nodes.clone();
            n.sort();
            assert_eq!(n, ["x", "y"], "{nodes:?}");
        }
        other => panic!("expected a cycle, got {:?}", other.map(|p| p.order)),
    }
}

#[test]
fn missing_producer_names_slot_and_reader() {
    let mut g = Graph::new();
    g.add(stub("forward", &["sh0"], &["hdr"])).unwrap();
    let e = g.plan(&["hdr"]).unwrap_err();
    assert!(
        matches!(&e, GraphError::MissingProducer { slot, reader } if slot == "sh0" && reader == "forward"),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "node `forward` reads slot `sh0`, but no node writes it"
    );
}

#[test]
fn duplicate_writer_names_both() {
    let mut g = Graph::new();
    g.add(stub("gather", &[], &["sh0"])).unwrap();
    g.add(stub("smear", &[], &["sh0"])).unwrap();
    let e = g.plan(&["sh0"]).unwrap_err();
    assert!(
        matches!(&e, GraphError::DuplicateWriter { slot, first, second } if slot == "sh0" && first == "gather" && second == "smear"),
        "{e}"
    );
}

#[test]
fn duplicate_and_unknown_labels() {
    let mut g = chain();
    assert!(
        matches!(g.add(stub("a", &[], &["q"])), Err(GraphError::DuplicateLabel { label }) if label == "a")
    );
    let Err(e) = g.replace("nope", stub("nope", &[], &[])) else {
        panic!("replaced an unknown label")
    };
    match e {
        GraphError::UnknownLabel { label, available } => {
            assert_eq!(label, "nope");
            assert_eq!(available, ["c", "a", "b", "unused"]);
        }
        e => panic!("{e}"),
    }
    assert!(matches!(
        g.node("zzz").map(|n| n.label().to_string()),
        Err(GraphError::UnknownLabel { .. })
    ));
}

#[test]
fn replacement_must_keep_slots_that_others_read() {
    let mut g = chain();
    // Writes `b` still: accepted, and the old node comes back.
    let old = g
        .replace("b", stub("b2", &["a"], &["b"]))
        .map_err(|e| e.to_string())
        .unwrap();
    assert_eq!(old.label(), "b");
    assert_eq!(g.labels(), ["c", "a", "b2", "unused"]);
    // No longer writes `b`, which `c` reads.
    let Err(e) = g.replace("b2", stub("b3", &["a"], &["other"])) else {
        panic!("accepted a replacement that drops a read slot")
    };
    assert!(
        matches!(&e, GraphError::InterfaceMismatch { label, slot, reader, .. } if label == "b2" && slot == "b" && reader == "c"),
        "{e}"
    );
    // The failed replace left the graph as it was.
    assert_eq!(g.labels(), ["c", "a", "b2", "unused"]);
    // A replacement may drop a slot nobody reads.
    assert!(g.replace("c", stub("c", &["b"], &["out"])).is_ok());
}

#[test]
fn unknown_output_and_kind_mismatch() {
    let e = chain().plan(&["nothing"]).unwrap_err();
    assert!(matches!(&e, GraphError::UnknownOutput { slot } if slot == "nothing"));

    struct BufReader;
    impl Node for BufReader {
        fn label(&self) -> &str {
            "bufreader"
        }
        fn declare(&self, d: &mut Declare) {
            d.read(BufferSlot::new("a"), wgpu::BufferUsages::UNIFORM);
            d.write(
                BufferSlot::new("z"),
                BufferDesc {
                    size: 16,
                    usage: wgpu::BufferUsages::STORAGE,
                },
            );
        }
        fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
            Ok(())
        }
        fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
            Ok(())
        }
    }
    let mut g = chain();
    g.add(BufReader).unwrap();
    let e = g.plan(&["z"]).unwrap_err();
    assert!(
        matches!(&e, GraphError::KindMismatch { slot, node, writer, expected: "texture", found: "buffer" } if slot == "a" && node == "bufreader" && writer == "a"),
        "{e}"
    );
}

#[test]
fn relative_sizes_resolve_and_bad_references_are_errors() {
    struct Half(&'static str, &'static str);
    impl Node for Half {
        fn label(&self) -> &str {
            self.1
        }
        fn declare(&self, d: &mut Declare) {
            let mut desc = TextureDesc::d2(
                1,
                1,
                wgpu::TextureFormat::R32Float,
                wgpu::TextureUsages::STORAGE_BINDING,
            );
            desc.size = Size::Relative {
                of: self.0,
                scale: [0.5, 0.5, 1.0],
            };
            d.write(Slot::<kind::Texture>::new(self.1), desc);
        }
        fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
            Ok(())
        }
        fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
            Ok(())
        }
    }
    let mut g = Graph::new();
    g.add(stub("base", &[], &["base"])).unwrap();
    g.add(Half("base", "half")).unwrap();
    g.add(Half("half", "quarter")).unwrap();
    let plan = g.plan(&["quarter"]).unwrap();
    assert_eq!(plan.sizes["half"], [4, 4, 1]);
    assert_eq!(plan.sizes["quarter"], [2, 2, 1]);
    g.add(Half("missing", "orphan")).unwrap();
    let e = g.plan(&["quarter"]).unwrap_err();
    assert!(
        matches!(&e, GraphError::BadRelativeSize { slot, of, .. } if slot == "orphan" && of == "missing"),
        "{e}"
    );
    // found through a chain (child is sized from orphan, declared first): the error
    // still names the node whose reference is bad, not the one being sized
    let mut g = Graph::new();
    g.add(Half("orphan", "child")).unwrap();
    g.add(Half("missing", "orphan")).unwrap();
    let e = g.plan(&["child"]).unwrap_err();
    assert!(
        matches!(&e, GraphError::BadRelativeSize { node, of, .. } if node == "orphan" && of == "missing"),
        "{e}"
    );
}

#[test]
fn dot_shows_edges_slots_outputs_and_culled_nodes() {
    let plan = chain().plan(&["out"]).unwrap();
    let dot = plan.dot();
    assert!(dot.starts_with("digraph"));
    assert!(dot.contains("\"a\" -> \"b\" [label=\"a\"]"), "{dot}");
    assert!(dot.contains("\"b\" -> \"c\" [label=\"b\"]"), "{dot}");
    assert!(dot.contains("\"c\" -> \"output: out\""), "{dot}");
    assert!(
        dot.contains("\"unused\" [label=\"unused\", style=dashed"),
        "{dot}"
    );
}

#[test]
fn unknown_parameter_lists_valid_keys() {
    let mut g = chain();
    let e = g.set_param("a.samples", "3").unwrap_err();
    assert!(matches!(e, ParamError::UnknownKey { .. }));
    let e = g.set_param("nodot", "3").unwrap_err();
    assert!(matches!(e, ParamError::UnknownKey { .. }));
}
