//! Per-node GPU timestamps.

use serde::Serialize;

/// One node's GPU time in one frame.
#[derive(Clone, Debug, Serialize)]
pub struct NodeTiming {
    /// Node label.
    pub label: String,
    /// GPU milliseconds from the end of the previous node that recorded a timed
    /// pass (for the first such node: its own start) to this node's end, so waits
    /// and untimed work before it count against it; 0 for a node that recorded no
    /// timed pass, `None` where the adapter has no timestamp queries.
    pub gpu_ms: Option<f64>,
}

/// Timings of one frame.
#[derive(Clone, Debug, Serialize)]
pub struct FrameTimings {
    /// Per node, in execution order.
    pub nodes: Vec<NodeTiming>,
    /// GPU milliseconds from the first timed node's start to the last one's end
    /// (the sum of the nodes' times where the ticks only rise); `None` without
    /// timestamp queries or when no node recorded a timed pass.
    pub gpu_ms: Option<f64>,
    /// Wall-clock milliseconds from submit to completion, as seen by the CPU.
    pub wall_ms: f64,
}

/// Query set and buffers for `2 * nodes` timestamps.
pub(crate) struct Timer {
    pub query_set: wgpu::QuerySet,
    pub resolve: wgpu::Buffer,
    pub count: u32,
    pub period_ns: f64,
}

impl Timer {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, nodes: usize) -> Timer {
        let count = (2 * nodes).max(2) as u32;
        Timer {
            query_set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("node timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count,
            }),
            resolve: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamp resolve"),
                size: count as u64 * 8,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            count,
            period_ns: queue.get_timestamp_period() as f64,
        }
    }

    /// Converts the resolved query buffer into per-node milliseconds (see [`decode`]).
    pub fn decode(
        &self,
        bytes: &[u8],
        labels: &[String],
        passes: &[u32],
    ) -> (Vec<NodeTiming>, Option<f64>) {
        let ticks: Vec<u64> = bytes
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().expect("chunks of 8")))
            .collect();
        decode(&ticks, self.period_ns, labels, passes)
    }
}

/// Converts timestamps into per-node milliseconds. `ticks[2 i]` and `ticks[2 i + 1]`
/// are node `i`'s start and end, `period_ns` the length of a tick, and `passes[i]`
/// how many timed passes node `i` recorded; a node with none did no GPU work (0 ms)
/// and its ticks are never read.
///
/// A node's time runs from the previous timed node's end (the first: from its own
/// start) to its own end, so barriers count against the node that waits, times add
/// up to the frame, and adapters that write a compute pass's timestamps only once
/// its dispatches are done (lavapipe) still charge the work to the right node. Ticks
/// that go backwards give 0, not a negative time.
fn decode(
    ticks: &[u64],
    period_ns: f64,
    labels: &[String],
    passes: &[u32],
) -> (Vec<NodeTiming>, Option<f64>) {
    let ms = |a: u64, b: u64| b.saturating_sub(a) as f64 * period_ns / 1e6;
    let timed: Vec<usize> = (0..labels.len()).filter(|&i| passes[i] > 0).collect();
    let nodes = labels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let prev = timed.iter().rev().find(|&&j| j < i);
            let gpu_ms = match (passes[i] > 0, prev) {
                (false, _) => 0.0,
                (true, Some(&j)) => ms(ticks[2 * j + 1], ticks[2 * i + 1]),
                (true, None) => ms(ticks[2 * i], ticks[2 * i + 1]),
            };
            NodeTiming {
                label: l.clone(),
                gpu_ms: Some(gpu_ms),
            }
        })
        .collect();
    let total = match (timed.first(), timed.last()) {
        (Some(&a), Some(&b)) => Some(ms(ticks[2 * a], ticks[2 * b + 1])),
        _ => None,
    };
    (nodes, total)
}

#[cfg(test)]
mod tests {
    use super::decode;

    fn labels(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("n{i}")).collect()
    }

    fn times(t: &(Vec<super::NodeTiming>, Option<f64>)) -> Vec<f64> {
        t.0.iter().map(|n| n.gpu_ms.unwrap()).collect()
    }

    #[test]
    fn a_node_runs_from_the_previous_end_to_its_own() {
        // ticks of 1 us: node 0 from 100 to 400, a gap (a barrier) to 450, node 1
        // ends at 1450; node 2 recorded nothing (its ticks are garbage); node 3 ends
        // at 1700
        let ticks = [100, 400, 450, 1450, 7, 3, 1500, 1700];
        let t = decode(&ticks, 1000.0, &labels(4), &[1, 2, 0, 1]);
        assert_eq!(times(&t), [0.3, 1.05, 0.0, 0.25]);
        assert_eq!(t.1, Some(1.6));
        assert_eq!(t.0[1].label, "n1");
    }

    #[test]
    fn work_is_charged_where_both_stamps_come_at_the_end() {
        // lavapipe writes a compute pass's two timestamps once its dispatches are
        // done, so a node's own start and end are equal; its work lies between the
        // previous node's end and its own
        let ticks = [500, 500, 2500, 2500, 2600, 2600];
        let t = decode(&ticks, 1.0, &labels(3), &[1, 1, 1]);
        assert_eq!(times(&t), [0.0, 0.002, 0.0001]);
        assert_eq!(t.1, Some(0.0021));
    }

    #[test]
    fn leading_untimed_nodes_and_backward_ticks() {
        // node 0 recorded nothing, so node 1's time runs from its own start; node 2's
        // end lies before node 1's (a reset clock): 0, not negative
        let ticks = [0, 0, 1000, 3000, 0, 2000];
        let t = decode(&ticks, 1.0, &labels(3), &[0, 1, 1]);
        assert_eq!(times(&t), [0.0, 0.002, 0.0]);
        assert_eq!(t.1, Some(0.001));
        // no timed node: no frame time
        let t = decode(&[0; 4], 1.0, &labels(2), &[0, 0]);
        assert_eq!((times(&t), t.1), (vec![0.0, 0.0], None));
    }
}
