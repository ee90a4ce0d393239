//! Graph logic without a GPU: every wiring error is typed and names nodes and slots.

use voxlight_graph::{
    kind, wgpu, BufferDesc, BufferSlot, Declare, Graph, GraphError, Node, ParamError, PrepareCtx,
    RecordCtx, Size, Slot, TextureDesc, TextureNeeds, TextureSlot,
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
    // labels `label.key=value` could not address are refused, by add and replace
    for bad in ["", "my.node", "a=b", "x,y", "two words"] {
        let Err(e) = g.add(stub(bad, &[], &["q"])) else {
            panic!("added a node labelled `{bad}`")
        };
        assert!(
            matches!(&e, GraphError::BadLabel { label, .. } if label == bad),
            "{e}"
        );
        assert!(
            matches!(
                g.replace("a", stub(bad, &[], &["a"])),
                Err(GraphError::BadLabel { .. })
            ),
            "replaced with `{bad}`"
        );
    }
    assert_eq!(g.labels(), ["c", "a", "b", "unused"]);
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
    // A replacement may drop a slot nobody reads: `out` is read by no node.
    assert!(g.replace("c", stub("c", &["b"], &["other"])).is_ok());
    assert_eq!(g.labels(), ["c", "a", "b2", "unused"]);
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

/// A node with two parameters.
struct WithParams {
    samples: u32,
    strength: f32,
}

impl Node for WithParams {
    fn label(&self) -> &str {
        "gather"
    }
    fn declare(&self, d: &mut Declare) {
        d.write(
            TextureSlot::new("vis"),
            volume(wgpu::TextureFormat::Rgba16Float),
        );
    }
    fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
        Ok(())
    }
    fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
        Ok(())
    }
    fn params(&self) -> serde_json::Value {
        serde_json::json!({ "samples": self.samples, "strength": self.strength })
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        let bad = |reason: &str| ParamError::InvalidValue {
            key: format!("gather.{key}"),
            value: value.to_string(),
            reason: reason.to_string(),
        };
        match key {
            "samples" => self.samples = value.parse().map_err(|_| bad("an integer"))?,
            "strength" => self.strength = value.parse().map_err(|_| bad("a number"))?,
            _ => {
                return Err(ParamError::UnknownKey {
                    key: key.to_string(),
                    valid: Vec::new(),
                })
            }
        }
        Ok(())
    }
}

#[test]
fn unknown_parameter_lists_valid_keys() {
    let mut g = chain();
    g.add(WithParams {
        samples: 24,
        strength: 0.75,
    })
    .unwrap();
    g.set_param("gather.samples", "8").unwrap();
    assert_eq!(g.params()["gather"]["samples"], 8);
    for key in ["a.samples", "nodot", "gather.sample", "nosuch.samples"] {
        match g.set_param(key, "3").unwrap_err() {
            ParamError::UnknownKey { key: k, valid } => {
                assert_eq!(k, key);
                assert_eq!(valid, ["gather.samples", "gather.strength"], "{key}");
            }
            e => panic!("{key}: {e}"),
        }
    }
    assert!(matches!(
        g.set_param("gather.samples", "many"),
        Err(ParamError::InvalidValue { .. })
    ));
    assert_eq!(g.params()["gather"]["samples"], 8);
}

/// A node that declares textures of chosen descriptors and reads with chosen needs.
struct Custom {
    label: &'static str,
    reads: Vec<(&'static str, TextureNeeds)>,
    writes: Vec<(&'static str, TextureDesc)>,
}

impl Node for Custom {
    fn label(&self) -> &str {
        self.label
    }
    fn technique(&self) -> &str {
        "my \"fast\" path\\n"
    }
    fn declare(&self, d: &mut Declare) {
        for (slot, needs) in &self.reads {
            d.read_texture(
                TextureSlot::new(slot),
                wgpu::TextureUsages::TEXTURE_BINDING,
                *needs,
            );
        }
        for (slot, desc) in &self.writes {
            d.write(TextureSlot::new(slot), desc.clone());
        }
    }
    fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
        Ok(())
    }
    fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
        Ok(())
    }
}

fn volume(format: wgpu::TextureFormat) -> TextureDesc {
    TextureDesc::d3([8, 8, 4], format, wgpu::TextureUsages::STORAGE_BINDING)
}

#[test]
fn a_reader_gets_the_format_and_dimension_it_needs_or_a_typed_error() {
    use wgpu::TextureFormat::{Rgba16Float, Rgba8Unorm};
    let reader = |needs| Custom {
        label: "forward",
        reads: vec![("sh0", needs)],
        writes: vec![(
            "hdr",
            TextureDesc::d2(4, 4, Rgba16Float, wgpu::TextureUsages::RENDER_ATTACHMENT),
        )],
    };
    let writer = |desc| Custom {
        label: "my_shadow",
        reads: vec![],
        writes: vec![("sh0", desc)],
    };
    let plan = |needs, desc| {
        let mut g = Graph::new();
        g.add(writer(desc)).unwrap();
        g.add(reader(needs)).unwrap();
        g.plan(&["hdr"])
            .map(|p| p.order.len())
            .map_err(|e| e.to_string())
    };
    assert_eq!(
        plan(TextureNeeds::d3(Rgba16Float), volume(Rgba16Float)),
        Ok(2)
    );
    assert_eq!(plan(TextureNeeds::ANY, volume(Rgba8Unorm)), Ok(2));
    let mut g = Graph::new();
    g.add(writer(volume(Rgba8Unorm))).unwrap();
    g.add(reader(TextureNeeds::d3(Rgba16Float))).unwrap();
    let e = g.plan(&["hdr"]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "node `forward` reads slot `sh0` as a D3 Rgba16Float texture, but `my_shadow` writes a D3 Rgba8Unorm texture"
    );
    assert!(
        matches!(&e, GraphError::DescMismatch { slot, reader, writer, format: Rgba8Unorm, .. } if slot == "sh0" && reader == "forward" && writer == "my_shadow"),
        "{e}"
    );
    let flat = TextureDesc::d2(8, 8, Rgba16Float, wgpu::TextureUsages::STORAGE_BINDING);
    let e = plan(TextureNeeds::d3(Rgba16Float), flat.clone()).unwrap_err();
    assert!(
        e.ends_with("as a D3 Rgba16Float texture, but `my_shadow` writes a D2 Rgba16Float texture"),
        "{e}"
    );
    // a dimension alone accepts any format
    let needs = TextureNeeds::dimension(wgpu::TextureDimension::D3);
    assert_eq!(plan(needs, volume(Rgba8Unorm)), Ok(2));
    let e = plan(needs, flat).unwrap_err();
    assert!(e.contains("as a D3 texture of any format"), "{e}");
    // too few mips: a reader sampling level 2 of a texture without a chain
    let e = plan(
        needs.with_min_mips(TextureNeeds::mips_for_level(1.5)),
        volume(Rgba8Unorm),
    )
    .unwrap_err();
    assert_eq!(
        e,
        "node `forward` reads slot `sh0` as a D3 texture of any format with at least 3 mips, \
         but `my_shadow` writes a D3 Rgba8Unorm texture with 1 mip"
    );
    assert_eq!(
        plan(needs.with_min_mips(3), volume(Rgba8Unorm).with_mips(3)),
        Ok(2)
    );
}

#[test]
fn a_mip_count_left_to_the_readers_is_as_many_as_the_running_readers_need() {
    use wgpu::TextureFormat::Rgba16Float;
    let d3 = TextureNeeds::dimension(wgpu::TextureDimension::D3);
    let reader = |label: &'static str, needs, out: &'static str| Custom {
        label,
        reads: vec![("pyramid", needs)],
        writes: vec![(out, volume(Rgba16Float))],
    };
    let mips = |readers: Vec<Custom>, outputs: &[&'static str]| {
        let mut g = Graph::new();
        g.add(Custom {
            label: "pyramid",
            reads: vec![],
            writes: vec![("pyramid", volume(Rgba16Float).with_mips_as_read(3))],
        })
        .unwrap();
        for r in readers {
            g.add(r).unwrap();
        }
        g.plan(outputs)
            .map(|p| p.mips["pyramid"])
            .map_err(|e| e.to_string())
    };
    // a reader of level 0 alone: one mip
    assert_eq!(mips(vec![reader("a", d3, "a")], &["a"]), Ok(1));
    assert_eq!(
        mips(vec![reader("a", d3.with_min_mips(1), "a")], &["a"]),
        Ok(1)
    );
    // the most any running reader needs
    assert_eq!(
        mips(
            vec![reader("a", d3.with_min_mips(2), "a"), reader("b", d3, "b"),],
            &["a", "b"]
        ),
        Ok(2)
    );
    // a culled reader does not count
    assert_eq!(
        mips(
            vec![reader("a", d3, "a"), reader("b", d3.with_min_mips(3), "b"),],
            &["a"]
        ),
        Ok(1)
    );
    // a requested output gets the whole chain
    assert_eq!(mips(vec![reader("a", d3, "a")], &["a", "pyramid"]), Ok(3));
    // more than the writer can have is an error, even for a culled reader
    let e = mips(
        vec![reader("a", d3, "a"), reader("b", d3.with_min_mips(4), "b")],
        &["a"],
    )
    .unwrap_err();
    assert!(
        e.contains(
            "node `b` reads slot `pyramid` as a D3 texture of any format with at least 4 mips"
        ),
        "{e}"
    );
    assert!(e.ends_with("with 3 mips"), "{e}");
}

#[test]
fn bad_sizes_and_writing_a_slot_twice_are_typed_errors() {
    use wgpu::TextureFormat::Rgba16Float;
    let plan_of = |writes: Vec<(&'static str, TextureDesc)>, out: &'static str| {
        let mut g = Graph::new();
        g.add(Custom {
            label: "w",
            reads: vec![],
            writes,
        })
        .unwrap();
        g.plan(&[out])
    };
    let e = plan_of(
        vec![(
            "t",
            TextureDesc::d2(0, 8, Rgba16Float, wgpu::TextureUsages::RENDER_ATTACHMENT),
        )],
        "t",
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "slot `t` (written by `w`) has a bad size: its width is 0"
    );
    let relative = |scale: [f32; 3], dimension| TextureDesc {
        size: Size::Relative { of: "base", scale },
        dimension,
        ..volume(Rgba16Float)
    };
    for bad in [f32::NAN, -1.0, 0.0, f32::INFINITY] {
        let e = plan_of(
            vec![
                ("base", volume(Rgba16Float)),
                ("t", relative([bad, 1.0, 1.0], wgpu::TextureDimension::D3)),
            ],
            "t",
        )
        .unwrap_err();
        assert!(
            matches!(&e, GraphError::BadSize { slot, node, why } if slot == "t" && node == "w" && why.contains("width scale")),
            "{bad}: {e}"
        );
    }
    // a 2D texture sized from a 3D one has one layer
    let p = plan_of(
        vec![
            ("base", volume(Rgba16Float)),
            ("t", relative([0.5, 0.5, 1.0], wgpu::TextureDimension::D2)),
        ],
        "t",
    )
    .unwrap();
    assert_eq!(p.sizes["t"], [4, 4, 1]);
    assert_eq!(p.sizes["base"], [8, 8, 4]);
    // a relative size that leads back to itself
    let e = plan_of(
        vec![
            (
                "x",
                TextureDesc {
                    size: Size::Relative {
                        of: "y",
                        scale: [1.0; 3],
                    },
                    ..volume(Rgba16Float)
                },
            ),
            (
                "y",
                TextureDesc {
                    size: Size::Relative {
                        of: "x",
                        scale: [1.0; 3],
                    },
                    ..volume(Rgba16Float)
                },
            ),
        ],
        "x",
    )
    .unwrap_err();
    assert!(
        matches!(
            &e,
            GraphError::BadRelativeSize {
                why: "leads back to itself",
                ..
            }
        ),
        "{e}"
    );
    // one node declaring a slot twice
    let e = plan_of(
        vec![("t", volume(Rgba16Float)), ("t", volume(Rgba16Float))],
        "t",
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "node `w` declares slot `t` twice among its writes"
    );
    // mip counts: none, or more than the extent halves in, at plan, not at allocation
    // (an 8x8x4 volume has 4 mips: 8, 4, 2, 1; a 64x64 2D texture 7)
    for (desc, why) in [
        (
            volume(Rgba16Float).with_mips(0),
            "it declares 0 mip levels (at least 1)",
        ),
        (
            volume(Rgba16Float).with_mips_as_read(0),
            "it declares 0 mip levels (at least 1)",
        ),
        (
            volume(Rgba16Float).with_mips(5),
            "it declares 5 mip levels, but a texture of extent [8, 8, 4] has at most 4",
        ),
        (
            TextureDesc::d2(64, 64, Rgba16Float, wgpu::TextureUsages::STORAGE_BINDING).with_mips(8),
            "it declares 8 mip levels, but a texture of extent [64, 64, 1] has at most 7",
        ),
    ] {
        let e = plan_of(vec![("t", desc)], "t").unwrap_err();
        assert!(
            matches!(&e, GraphError::BadSize { slot, node, why: w } if slot == "t" && node == "w" && w == why),
            "{e}"
        );
    }
    let full = plan_of(vec![("t", volume(Rgba16Float).with_mips(4))], "t").unwrap();
    assert_eq!(full.mips["t"], 4);
}

#[test]
fn mips_for_a_level_saturate() {
    assert_eq!(TextureNeeds::mips_for_level(0.0), 1);
    assert_eq!(TextureNeeds::mips_for_level(1.5), 3);
    assert_eq!(TextureNeeds::mips_for_level(-2.0), 1);
    assert_eq!(TextureNeeds::mips_for_level(f32::INFINITY), u32::MAX);
    assert_eq!(TextureNeeds::mips_for_level(1e20), u32::MAX);
}

#[test]
fn dot_escapes_what_custom_nodes_report() {
    let mut g = Graph::new();
    g.add(Custom {
        label: "quo\"te",
        reads: vec![],
        writes: vec![("t", volume(wgpu::TextureFormat::Rgba16Float))],
    })
    .unwrap();
    let dot = g.plan(&["t"]).unwrap().dot();
    assert!(
        dot.contains(r#""quo\"te" [label="quo\"te\n(my \"fast\" path\\n)"];"#),
        "{dot}"
    );
    assert!(dot.contains(r#""quo\"te" -> "output: t""#), "{dot}");
    // every quote is escaped or delimits a string: the unescaped ones pair up
    for line in dot.lines() {
        let unescaped = line.replace("\\\\", "").replace("\\\"", "");
        assert_eq!(unescaped.matches('"').count() % 2, 0, "{line}");
    }
}

#[test]
fn a_reader_that_needs_an_exact_size_gets_it_or_a_typed_error() {
    use wgpu::TextureFormat::Rgba16Float;
    let plan = |needs: TextureNeeds| {
        let mut g = Graph::new();
        g.add(Custom {
            label: "forward",
            reads: vec![],
            writes: vec![(
                "hdr",
                TextureDesc::d2(64, 36, Rgba16Float, wgpu::TextureUsages::RENDER_ATTACHMENT),
            )],
        })
        .unwrap();
        g.add(Custom {
            label: "fog",
            reads: vec![("hdr", needs)],
            writes: vec![(
                "hdr_fog",
                TextureDesc::d2(64, 36, Rgba16Float, wgpu::TextureUsages::RENDER_ATTACHMENT),
            )],
        })
        .unwrap();
        g.plan(&["hdr_fog"]).map(|p| p.order.len())
    };
    let needs = TextureNeeds::d2(Rgba16Float);
    assert_eq!(plan(needs.with_size([64, 36, 1])).unwrap(), 2);
    let e = plan(needs.with_size([32, 18, 1])).unwrap_err();
    assert_eq!(
        e.to_string(),
        "node `fog` reads slot `hdr` at 32x18, but `forward` writes it at 64x36"
    );
    assert!(
        matches!(&e, GraphError::SizeMismatch { slot, reader, writer, needs: [32, 18, 1], size: [64, 36, 1] }
            if slot == "hdr" && reader == "fog" && writer == "forward"),
        "{e}"
    );
}

#[test]
fn shader_validation_allows_only_what_every_device_has() {
    let plain = "@compute @workgroup_size(1) fn main() { var x: f32 = 1.0; x = x * 2.0; }";
    assert_eq!(voxlight_graph::validate_wgsl("plain", plain), Ok(()));
    // f64 is a capability some adapters lack: refused here, not on a user's device
    let f64_shader = "@compute @workgroup_size(1) fn main() { var x: f64 = 1.0lf; x = x * 2.0lf; }";
    let e = voxlight_graph::validate_wgsl("doubles", f64_shader).unwrap_err();
    assert!(e.contains("doubles") && e.contains("FLOAT64"), "{e}");
}
