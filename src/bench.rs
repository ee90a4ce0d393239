//! `voxlight bench`: per-node GPU time over many frames.

use serde::Serialize;

use crate::{Error, Renderer};

/// One node's timing summary.
#[derive(Clone, Debug, Serialize)]
pub struct NodeStats {
    /// Node label.
    pub label: String,
    /// Median GPU milliseconds.
    pub gpu_ms_median: Option<f64>,
    /// 95th percentile GPU milliseconds.
    pub gpu_ms_p95: Option<f64>,
}

/// A benchmark report (the `--json` file).
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Scene name or path.
    pub scene: String,
    /// Adapter description.
    pub adapter: String,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Frames measured (after warm-up).
    pub frames: usize,
    /// Per node, in execution order.
    pub nodes: Vec<NodeStats>,
    /// Median GPU milliseconds per frame (wall-clock when the adapter has no timestamps).
    pub frame_ms_median: f64,
    /// 95th percentile per frame.
    pub frame_ms_p95: f64,
    /// Whether the frame figures are GPU timestamps (true) or CPU wall-clock (false).
    pub gpu_timestamps: bool,
    /// Parameters of every node.
    pub params: serde_json::Value,
}

/// Median and 95th percentile (nearest rank) of `v`.
pub fn median_p95(v: &mut [f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    let rank = ((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1;
    (median, v[rank])
}

/// Runs `warmup` then `frames` frames and summarises them.
pub fn bench(
    r: &mut Renderer,
    scene: &str,
    warmup: usize,
    frames: usize,
) -> Result<BenchReport, Error> {
    if frames == 0 {
        return Err(Error::Arg {
            name: "--frames",
            reason: "must be at least 1".into(),
        });
    }
    for _ in 0..warmup {
        r.frame()?;
    }
    let mut runs = Vec::with_capacity(frames);
    for _ in 0..frames {
        runs.push(r.frame()?);
    }
    let labels: Vec<String> = runs[0].nodes.iter().map(|n| n.label.clone()).collect();
    let nodes = labels
        .iter()
        .enumerate()
        .map(|(i, label)| {
            let mut v: Vec<f64> = runs.iter().filter_map(|f| f.nodes[i].gpu_ms).collect();
            let (m, p) = if v.is_empty() {
                (None, None)
            } else {
                let (m, p) = median_p95(&mut v);
                (Some(m), Some(p))
            };
            NodeStats {
                label: label.clone(),
                gpu_ms_median: m,
                gpu_ms_p95: p,
            }
        })
        .collect();
    let gpu_timestamps = runs.iter().all(|f| f.gpu_ms.is_some());
    let mut totals: Vec<f64> = runs
        .iter()
        .map(|f| {
            if gpu_timestamps {
                f.gpu_ms.unwrap_or(f.wall_ms)
            } else {
                f.wall_ms
            }
        })
        .collect();
    let (frame_ms_median, frame_ms_p95) = median_p95(&mut totals);
    Ok(BenchReport {
        scene: scene.to_string(),
        adapter: r.gpu.describe(),
        width: r.size[0],
        height: r.size[1],
        frames,
        nodes,
        frame_ms_median,
        frame_ms_p95,
        gpu_timestamps,
        params: r.graph.params(),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_and_p95() {
        let mut v = vec![5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(super::median_p95(&mut v), (3.0, 5.0));
        let mut v: Vec<f64> = (1..=100).map(|x| x as f64).collect();
        assert_eq!(super::median_p95(&mut v), (50.5, 95.0));
    }
}
