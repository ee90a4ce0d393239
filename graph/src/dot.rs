//! Graphviz output of a plan: nodes that run, culled nodes dashed, edges named by slot.

use crate::graph::Plan;
use std::fmt::Write;

/// DOT text of a plan.
pub fn to_dot(plan: &Plan) -> String {
    let mut s = String::from(
        "digraph voxlight {\n  rankdir=LR;\n  node [shape=box, fontname=\"monospace\"];\n",
    );
    for (i, label) in plan.labels.iter().enumerate() {
        let culled = !plan.order.contains(&i);
        let tech = &plan.techniques[i];
        let text = if tech != label {
            format!("{label}\\n({tech})")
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
            plan.labels[from],
            plan.labels[to],
            slots.join(", ")
        );
    }
    for o in &plan.outputs {
        if let Some(w) = plan
            .decls
            .iter()
            .position(|d| d.writes.iter().any(|x| x.slot == *o))
        {
            let _ = writeln!(s, "  \"output: {o}\" [shape=ellipse];");
            let _ = writeln!(
                s,
                "  \"{}\" -> \"output: {o}\" [label=\"{o}\"];",
                plan.labels[w]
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
