//! Per-node GPU timestamps.

use serde::Serialize;

/// One node's GPU time in one frame.
#[derive(Clone, Debug, Serialize)]
pub struct NodeTiming {
    /// Node label.
    pub label: String,
    /// GPU milliseconds between the timestamps written before and after the node's
    /// commands; `None` where the adapter has no timestamp queries.
    pub gpu_ms: Option<f64>,
}

/// Timings of one frame.
#[derive(Clone, Debug, Serialize)]
pub struct FrameTimings {
    /// Per node, in execution order.
    pub nodes: Vec<NodeTiming>,
    /// GPU milliseconds from the first node's start to the last node's end.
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

    /// Converts resolved ticks into per-node milliseconds. `passes[i]` is how many
    /// timed passes node `i` recorded; a node with none did no GPU work (0 ms).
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
        let ms = |a: u64, b: u64| b.saturating_sub(a) as f64 * self.period_ns / 1e6;
        let timed: Vec<usize> = (0..labels.len()).filter(|&i| passes[i] > 0).collect();
        // A node's time runs from the previous timed node's end (the first: from its
        // own start) to its own end, so barriers count against the node that waits,
        // times add up to the frame, and adapters that write a compute pass's
        // timestamps only once its dispatches are done (lavapipe) still attribute the
        // work to the right node.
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
}
