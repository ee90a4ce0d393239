//! Graphviz output of a plan: nodes that run, culled nodes dashed, edges named by slot.

use crate::graph::Plan;
use std::fmt::Write;

/// `text` inside a DOT double-quoted string: `"` and `\` escaped, newlines as `\n`.
fn esc(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out
}

/// DOT text of a plan. Labels, techniques and slot names are escaped, so any
/// text a custom node reports gives valid DOT.
pub fn to_dot(plan: &Plan) -> String {
    let mut s = String::from(
        "digraph voxlight {\n  rankdir=LR;\n  node [shape=box, fontname=\"monospace\"];\n",
    );
    for (i, raw) in plan.labels.iter().enumerate() {
        let culled = !plan.order.contains(&i);
        let tech = &plan.techniques[i];
        let label = esc(raw);
        let text = if tech != raw {
            format!("{label}\\n({})", esc(tech))
        } else {
            label.clone()
        };
        let style = if culled {
            ", style=dashed, color=gray, fontcolor=gray"
        } else {
            ""
        };
        let _ = writeln!(s, "  \"{label}\" [label=\"{text}\"{style}];");
    }
    // one arrow per pair of nodes, labelled with every slot it carries
    let mut pairs: Vec<((usize, usize), Vec<&str>)> = Vec::new();
    for e in &plan.edges {
        match pairs.iter_mut().find(|(k, _)| *k == (e.from, e.to)) {
            Some((_, slots)) => slots.push(e.slot),
            None => pairs.push(((e.from, e.to), vec![e.slot])),
        }
    }
    for ((from, to), slots) in pairs {
        let _ = writeln!(
            s,
            "  \"{}\" -> \"{}\" [label=\"{}\"];",
            esc(&plan.labels[from]),
            esc(&plan.labels[to]),
            esc(&slots.join(", "))
        );
    }
    for o in &plan.outputs {
        if let Some(w) = plan
            .decls
            .iter()
            .position(|d| d.writes.iter().any(|x| x.slot == *o))
        {
            let o = esc(o);
            let _ = writeln!(s, "  \"output: {o}\" [shape=ellipse];");
            let _ = writeln!(
                s,
                "  \"{}\" -> \"output: {o}\" [label=\"{o}\"];",
                esc(&plan.labels[w])
            );
        }
    }
    s.push_str("}\n");
    s
}

impl Plan {
    /// DOT text of this plan.
    pub fn dot(&self) -> String {
        to_dot(self)
    }
}
