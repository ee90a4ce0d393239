//! Public API: typed errors, collision grids, plotting and the bench hook.

use voxlight_flip::scenes::{DamBreak, GasPlume};
use voxlight_flip::{
    bench_report, downsample_coverage, plot_particles, BenchConfig, Emitter, EmitterShape,
    FlipError, GridFrame, Particle, Particles, Sim, SimParams, SolidGrid, SolidScene,
};

#[test]
fn bad_parameters_are_typed_errors() {
    let bad = |p: SimParams| matches!(Sim::new(p), Err(FlipError::InvalidParameter { .. }));
    assert!(bad(SimParams {
        cell_size: 0.0,
        ..SimParams::water()
    }));
    assert!(bad(SimParams {
        cell_size: -1.0,
        ..SimParams::water()
    }));
    assert!(bad(SimParams {
        cell_size: f32::NAN,
        ..SimParams::water()
    }));
    assert!(bad(SimParams {
        dims: [1, 32, 8],
        ..SimParams::water()
    }));
    assert!(bad(SimParams {
        flip_blend: 1.5,
        ..SimParams::water()
    }));
    let mut p = SimParams::water();
    p.water.gravity[1] = f32::NAN;
    assert!(bad(p));
    let mut p = SimParams::water();
    p.pressure.tolerance = 0.0;
    assert!(bad(p));

    let mut sim = Sim::new(SimParams::water()).unwrap();
    assert!(sim.step(f32::NAN).is_err());
    assert!(sim.step(-1.0).is_err());
    assert!(sim.set_cell_size(0.0).is_err());
    assert!(sim.track([f32::INFINITY, 0.0, 0.0]).is_err());
    let e = Emitter::new(EmitterShape::Mesh {
        positions: vec![[0.0; 3]; 3],
        indices: vec![0, 1, 5],
    });
    assert!(sim.add_emitter(e).is_err());
    let e = Emitter::new(EmitterShape::Sphere {
        centre: [0.0; 3],
        radius: -1.0,
    });
    assert!(sim.emit_burst(&e, 10).is_err());
    assert!(sim
        .set_solid_scene(SolidScene::new().with_sphere([0.5; 3], 0.0))
        .is_err());
    assert!(matches!(
        downsample_coverage(&[0.0; 10], [4, 4, 4], [2, 2, 2], 0.5),
        Err(FlipError::LengthMismatch { .. })
    ));
    assert!(matches!(
        downsample_coverage(&[0.0; 27], [3, 3, 3], [2, 2, 2], 0.5),
        Err(FlipError::Dimensions(_))
    ));
    assert!(downsample_coverage(&[0.0; 8], [2, 2, 2], [1, 1, 1], 1.5).is_err());

    // a solid grid with the sim's dims but too few cells
    let mut solid = SolidGrid::empty(SimParams::water().dims);
    solid.solid.pop();
    assert!(matches!(
        sim.set_solid_grid(solid),
        Err(FlipError::LengthMismatch {
            name: "solid.solid",
            ..
        })
    ));
    // scrolling or tracking past 2^11 cells, where f32 world positions, rounded
    // three times a substep, would come near the wall margin
    assert!(sim.scroll([i64::MAX, 0, 0]).is_err());
    assert!(sim.scroll([0, i64::MIN, 0]).is_err());
    assert!(sim.track([1e30, 0.0, 0.0]).is_err());
    let far = sim
        .scroll([2048, 0, 0])
        .expect_err("a grid past 2^11 cells");
    assert!(far.to_string().contains("2^11"), "{far}");
    let origin = sim.frame().origin_cell;
    let to_edge = 2048 - origin[0] - sim.frame().dims[0] as i64;
    assert!(sim.scroll([to_edge, 0, 0]).is_ok(), "up to the limit");
    assert!(sim.scroll([1, 0, 0]).is_err(), "one cell past the limit");
    assert!(sim.scroll([-to_edge, 0, 0]).is_ok());
    // a cell so small that the grid's centre lies past 2^11 cells
    assert!(sim.set_cell_size(1e-30).is_err());
    assert!(sim.scroll([3, -2, 1]).is_ok());
    // centred on the origin a tiny cell keeps the grid within the limit, but
    // would scale particles_per_cell to 0
    let mut at0 = Sim::new(SimParams {
        centre: [0.0; 3],
        ..SimParams::water()
    })
    .unwrap();
    let e = at0
        .set_cell_size(1e-30)
        .expect_err("particles_per_cell of 0");
    assert!(e.to_string().contains("particles_per_cell"), "{e}");
    assert!(at0.set_cell_size(1.0 / 24.0).is_ok());
    // ... refused when the sim is built that way too
    let e = Sim::new(SimParams {
        cell_size: 1e-30,
        ..SimParams::water()
    })
    .err()
    .expect("a grid past 2^11 cells was built");
    assert!(e.to_string().contains("2^11"), "{e}");
    // sizes past what 32-bit particle indices, memory or a plot can hold
    assert!(bad(SimParams {
        max_particles: (1 << 31) + 1,
        ..SimParams::water()
    }));
    assert!(voxlight_flip::fill_box_lattice(
        [0.0; 3],
        [1.0; 3],
        [1 << 11, 1 << 11, 1 << 10],
        0.0,
        1,
        Particle::default()
    )
    .is_err());
    let big = GridFrame::centred([4096, 4096, 4], 1.0, [0.0; 3]);
    let fine = SolidScene {
        samples_per_axis: 16,
        ..SolidScene::new().with_sphere([0.0; 3], 1.0)
    };
    assert!(matches!(
        fine.rasterize(&big),
        Err(FlipError::InvalidParameter {
            name: "samples_per_axis",
            ..
        })
    ));
}

#[test]
fn added_particles_are_checked() {
    let mut sim = Sim::new(SimParams::water()).unwrap();
    let inside = sim.frame().to_world([10.5, 10.5, 4.5]);
    let at = |f: fn(&mut Particle)| {
        let mut p = Particle {
            position: inside,
            ..Default::default()
        };
        f(&mut p);
        p
    };
    let mut ps = Particles::default();
    ps.push(at(|_| {}));
    ps.push(at(|p| p.temperature = f32::NAN));
    ps.push(at(|p| p.density = f32::INFINITY));
    ps.push(at(|p| p.lifetime = f32::NAN));
    ps.push(at(|p| p.age = f32::NAN));
    ps.push(at(|p| p.velocity[2] = f32::NAN));
    ps.push(at(|p| p.lifetime = 2.0));
    // kept by the attribute checks but removed by the re-sort's rules: not counted
    ps.push(at(|p| p.velocity[0] = 1e9));
    ps.push(at(|p| {
        p.age = 3.0;
        p.lifetime = 2.0
    }));
    assert_eq!(sim.add_particles(&ps), Ok(2));
    // streams of different lengths
    ps.temperature.pop();
    assert_eq!(
        sim.add_particles(&ps),
        Err(FlipError::LengthMismatch {
            name: "particles.temperature",
            expected: 9,
            actual: 8
        })
    );
    assert_eq!(sim.particles().len(), 2);
}

#[test]
fn repeated_bursts_draw_new_particles_and_stop_at_the_cap() {
    let mut sim = Sim::new(SimParams {
        max_particles: 1000,
        ..SimParams::water()
    })
    .unwrap();
    let c = sim.frame().to_world([32.0, 16.0, 4.0]);
    let e = Emitter::new(EmitterShape::Sphere {
        centre: c,
        radius: 0.05,
    });
    assert_eq!(sim.emit_burst(&e, 300), Ok(300));
    assert_eq!(sim.emit_burst(&e, 300), Ok(300));
    let p = sim.particles();
    let mut pos: Vec<[u32; 3]> = (0..p.len())
        .map(|i| [p.px[i].to_bits(), p.py[i].to_bits(), p.pz[i].to_bits()])
        .collect();
    pos.sort();
    pos.dedup();
    assert_eq!(pos.len(), 600, "the second burst repeated the first");
    // the first burst of an emitter that also streams does not repeat its stream
    let mut both = Sim::new(SimParams::water()).unwrap();
    let mut stream = e.clone();
    stream.rate = 600.0;
    both.add_emitter(stream).unwrap();
    assert_eq!(both.emit_burst(&e, 50), Ok(50));
    both.step(1.0 / 60.0).unwrap();
    let q = both.particles();
    let mut at: Vec<[u32; 3]> = (0..q.len())
        .map(|i| [q.px[i].to_bits(), q.py[i].to_bits(), q.pz[i].to_bits()])
        .collect();
    let n = at.len();
    assert!(n > 50, "the stream spawned nothing");
    at.sort();
    at.dedup();
    assert_eq!(at.len(), n, "the burst repeated the stream's particles");
    // no more than there is room for
    assert_eq!(sim.emit_burst(&e, usize::MAX), Ok(400));
    assert_eq!(sim.emit_burst(&e, 10), Ok(0));
    assert_eq!(sim.particles().len(), 1000);
}

#[test]
fn pcg_reports_a_non_finite_right_hand_side_as_unconverged() {
    use voxlight_flip::pressure::{pcg, PoissonSystem};
    use voxlight_flip::{CellType, PressureParams};
    let dims = [4, 4, 2];
    let cells = vec![CellType::Fluid; 32];
    let sys = PoissonSystem::new(dims, &cells, false);
    let mut b = vec![1.0; sys.len()];
    b[5] = f64::NAN;
    let mut x = vec![0.0; sys.len()];
    let s = pcg(&sys, &b, &mut x, &PressureParams::default());
    assert!(!s.converged && s.final_residual.is_nan(), "{s:?}");
    assert!(x.iter().all(|&v| v == 0.0));
    b[5] = 1.0;
    let s = pcg(&sys, &b, &mut x, &PressureParams::default());
    assert!(s.converged && s.final_residual.is_finite(), "{s:?}");
    // the system's fields are public: a non-finite diagonal is unconverged too,
    // not a NaN residual read as zero
    let mut bad = sys.clone();
    bad.diag[0] = f64::INFINITY;
    let mut x = vec![0.0; bad.len()];
    let s = pcg(&bad, &b, &mut x, &PressureParams::default());
    assert!(!s.converged, "{s:?}");
    assert_eq!(s.iterations, 0, "{s:?}");
}

#[test]
fn coverage_downsampling_and_shape_rasterisation() {
    // 4x4x4 fine grid, the x < 2 half fully covered, plus a quarter-covered
    // coarse cell at x >= 2, y < 2, z < 2
    let mut cov = vec![0.0f32; 64];
    for k in 0..4 {
        for j in 0..4 {
            for i in 0..4 {
                let c = i + 4 * (j + 4 * k);
                if i < 2 || (i == 2 && j == 0 && k < 2) {
                    cov[c] = 1.0;
                }
            }
        }
    }
    let s = downsample_coverage(&cov, [4, 4, 4], [2, 2, 2], 0.5).unwrap();
    assert_eq!(s.count(), 4);
    assert!(s.get(0, 0, 0) && s.get(0, 1, 1) && !s.get(1, 0, 0));
    let s = downsample_coverage(&cov, [4, 4, 4], [2, 2, 2], 0.25).unwrap();
    assert_eq!(s.count(), 5);
    assert!(s.get(1, 0, 0));

    let frame = GridFrame::centred([32, 32, 32], 1.0 / 32.0, [0.5; 3]);
    let r = 0.25f32;
    let s = SolidScene::new()
        .with_sphere([0.5; 3], r)
        .rasterize(&frame)
        .unwrap();
    let expect = 4.0 / 3.0 * std::f32::consts::PI * (r * 32.0).powi(3);
    let got = s.count() as f32;
    println!("sphere r = 8 cells: {got} solid cells, analytic volume {expect:.1}");
    assert!((got / expect - 1.0).abs() < 0.05);
}

#[test]
fn particles_avoid_a_solid_sphere() {
    let mut sc = DamBreak::lbp2();
    sc.column_cells = 10;
    let mut sim = sc.build().unwrap();
    let h = sc.cell_size;
    sim.set_solid_scene(SolidScene::new().with_sphere([25.0 * h, 4.0 * h, 4.0 * h], 4.0 * h))
        .unwrap();
    let n0 = sim.particles().len();
    for _ in 0..60 {
        // the sort removes a particle found in a solid cell, so the removal count,
        // not the particles left, tells whether one got in
        let s = sim.step(1.0 / 120.0).unwrap();
        assert_eq!(s.removed.in_solid, 0, "particles entered the sphere");
        assert_eq!(sim.misplaced_particle(), None);
    }
    // none lost at all, and the water did reach the sphere (the column's front is
    // past its near side at x = 21 cells)
    assert_eq!(sim.particles().len(), n0);
    let front = sim.particles().px.iter().fold(0.0f32, |m, &x| m.max(x)) / h;
    assert!(front > 21.0, "the front stopped at {front} cells");
}

#[test]
fn plot_has_particles_and_solids() {
    let mut sim = DamBreak::lbp2().build().unwrap();
    sim.set_solid_scene(SolidScene::new().with_box([0.25, 0.0, 0.0], [0.27, 0.05, 1.0]))
        .unwrap();
    let img = plot_particles(&sim, 128, 64).unwrap();
    assert_eq!(img.len(), 128 * 64 * 4);
    let bg = [16u8, 18, 24, 255];
    let lit = img.chunks_exact(4).filter(|p| *p != bg).count();
    assert!(lit > 500, "{lit} non-background pixels");
    assert!(plot_particles(&sim, 0, 10).unwrap().is_empty());
    assert!(plot_particles(&sim, usize::MAX, 2).is_err());
    assert!(plot_particles(&sim, 1 << 15, 1 << 14).is_err());
    let mut gas = GasPlume::default().build().unwrap();
    for _ in 0..10 {
        gas.step(1.0 / 60.0).unwrap();
    }
    assert_eq!(plot_particles(&gas, 64, 32).unwrap().len(), 64 * 32 * 4);
}

#[test]
fn params_round_trip_through_serde() {
    let p = SimParams::gas();
    let s = serde_json::to_string(&p).unwrap();
    let q: SimParams = serde_json::from_str(&s).unwrap();
    assert_eq!(p, q);
    let partial: SimParams = serde_json::from_str(r#"{"flip_blend": 0.5}"#).unwrap();
    assert_eq!(partial.flip_blend, 0.5);
    assert_eq!(partial.dims, [64, 32, 8]);
}

#[test]
fn bench_report_runs_and_serialises() {
    let cfg = BenchConfig {
        warmup_steps: 1,
        steps: 3,
        large: false,
        threads: vec![1],
    };
    let r = bench_report(&cfg).unwrap();
    assert_eq!(r.cases.len(), 1);
    let c = &r.cases[0];
    assert_eq!(c.particles, 16384);
    assert!(c.step_ms > 0.0 && c.pressure_iterations >= 1.0);
    let json = serde_json::to_string(&r).unwrap();
    assert!(json.contains("dam16k"));
    assert!(r.to_markdown().contains("| dam16k |"));
    assert!(bench_report(&BenchConfig { steps: 0, ..cfg }).is_err());
}

#[test]
fn demo_frames_produce_csv_rows() {
    use voxlight_flip::scenes::{Demo, FrameRecord};
    for kind in [voxlight_flip::SimKind::Water, voxlight_flip::SimKind::Gas] {
        let mut demo = Demo::new(kind).unwrap();
        let mut last = None;
        for _ in 0..3 {
            last = Some(demo.step_frame(1.0 / 60.0).unwrap());
        }
        let rec = last.unwrap();
        assert_eq!(rec.frame, 2);
        let row = rec.csv_row();
        assert_eq!(
            row.split(',').count(),
            FrameRecord::CSV_HEADER.split(',').count()
        );
        assert!(rec.particles > 0);
        assert_eq!(
            plot_particles(demo.sim(), 32, 16).unwrap().len(),
            32 * 16 * 4
        );
    }
}

#[test]
fn the_first_step_of_an_emitter_counts_its_particles_speed() {
    // an empty sim with an emitter throwing particles at 6 m/s: the step that spawns
    // them must already take substeps for their speed, not for the (zero) speed of
    // the particles that were there before it
    let params = SimParams {
        max_substeps: 64,
        ..SimParams::water()
    };
    let h = params.cell_size;
    let mut sim = Sim::new(params).unwrap();
    let mut e = Emitter::new(EmitterShape::Box {
        min: sim.frame().to_world([4.0, 10.0, 0.0]),
        max: sim.frame().to_world([8.0, 20.0, 8.0]),
    });
    e.rate = 4000.0;
    e.velocity = [6.0, 2.0, 0.0];
    assert!((e.max_speed() - 40f32.sqrt()).abs() < 1e-4);
    sim.add_emitter(e).unwrap();
    let dt = 1.0 / 60.0;
    let s = *sim.step(dt).unwrap();
    assert!(s.spawned > 0);
    let moved = 40f32.sqrt() * s.substep_dt as f32 / h;
    println!(
        "first emitting step: {} substeps, {moved:.2} cells per substep at the emitter's speed",
        s.substeps
    );
    assert!(
        moved <= sim.params().cfl * 1.01,
        "{moved} cells per substep at CFL {}",
        sim.params().cfl
    );
    // a spinning emitter: the rim speed counts
    let mut spin = Emitter::new(EmitterShape::Sphere {
        centre: [1.0, 0.0, 0.0],
        radius: 0.5,
    });
    spin.angular_velocity = [0.0, 0.0, 2.0];
    spin.explosiveness = -0.25;
    assert!((spin.max_speed() - (2.0 * 1.5 + 0.25)).abs() < 1e-5);
}

#[test]
fn switching_a_sim_to_gas_remarks_its_cells() {
    // water marks cells without particles as air; gas has no air. The markers must
    // follow a change of kind at once, not at the next spawn
    let mut sim = DamBreak::lbp2().build().unwrap();
    assert!(sim.cells().contains(&voxlight_flip::CellType::Air));
    let mut p = *sim.params();
    p.kind = voxlight_flip::SimKind::Gas;
    sim.set_params(p).unwrap();
    assert!(
        !sim.cells().contains(&voxlight_flip::CellType::Air),
        "air cells left in a gas sim"
    );
}

#[test]
fn a_substep_longer_than_the_extrapolated_layers_still_moves_its_particles() {
    // A small blob thrown down at 10 m/s, one substep per step (cfl 10): the substep
    // moves 5.3 cells, past the 2 layers the velocity is extrapolated by default. The
    // advection's midpoint lies outside them, so without a wider extrapolation it
    // reads velocity 0 there and the blob does not move.
    let params = SimParams {
        cfl: 10.0,
        max_substeps: 1,
        centre: [0.0, 0.0, 0.0],
        ..SimParams::water()
    };
    let h = params.cell_size;
    let mut sim = Sim::new(params).unwrap();
    let f = *sim.frame();
    let mut ps = Particles::default();
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                let g = [
                    30.25 + 0.5 * i as f32,
                    20.25 + 0.5 * j as f32,
                    3.25 + 0.5 * k as f32,
                ];
                ps.push(Particle {
                    position: f.to_world(g),
                    velocity: [0.0, -10.0, 0.0],
                    ..Default::default()
                });
            }
        }
    }
    assert_eq!(sim.add_particles(&ps), Ok(64));
    let y0 = mean_y(&sim);
    let dt = 1.0f32 / 60.0;
    let s = *sim.step(dt).unwrap();
    let moved = (mean_y(&sim) - y0) / h as f64;
    let t = dt as f64;
    let want = (-10.0 * t - 0.5 * 9.81 * t * t) / h as f64;
    println!(
        "one substep of {} s: moved {moved:.3} cells, free fall {want:.3}; {} extrapolation layers",
        s.substep_dt, s.extrapolation_layers
    );
    assert_eq!(s.substeps, 1);
    assert!(
        s.extrapolation_layers >= 7,
        "{} layers",
        s.extrapolation_layers
    );
    assert!(
        ((moved - want) / want).abs() < 0.02,
        "moved {moved} cells, free fall {want}"
    );
}

fn mean_y(sim: &Sim) -> f64 {
    let p = sim.particles();
    p.py.iter().map(|&y| y as f64).sum::<f64>() / p.len() as f64
}

#[test]
fn scene_builders_refuse_sizes_that_overflow() {
    use voxlight_flip::scenes::HydrostaticTank;
    for sc in [
        DamBreak {
            tank_margin_cells: usize::MAX,
            ..DamBreak::lbp2()
        },
        DamBreak {
            column_cells: usize::MAX / 2,
            ..DamBreak::lbp2()
        },
        DamBreak {
            lattice: [1 << 32, 1 << 32, 1],
            ..DamBreak::lbp2()
        },
    ] {
        let e = sc
            .build()
            .err()
            .expect("an overflowing dam break was built");
        assert!(matches!(e, FlipError::InvalidParameter { .. }), "{e}");
    }
    let e = HydrostaticTank {
        per_axis: 1 << 22,
        ..HydrostaticTank::default()
    }
    .build()
    .err()
    .expect("an overflowing tank was built");
    assert!(matches!(e, FlipError::InvalidParameter { .. }), "{e}");
    let e = downsample_coverage(&[], [usize::MAX, 2, 1], [1, 1, 1], 0.5).unwrap_err();
    assert!(matches!(e, FlipError::Dimensions(_)), "{e}");
}
