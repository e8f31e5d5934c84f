//! Criterion benchmarks (run by hand: `cargo bench`; not part of CI).
//!
//! (a) the reduced 3-mode model of the 30 s spin-up at dt = 1e-3, integration only and end to end;
//! (b) the full 10 m + 1 m right-angle model at 20 + 2 and 200 + 20 elements;
//!     The 20 + 2 case is also timed in its two halves: 15 s of spin-up (every step refactors)
//!     and 15 s at the steady spin rate (one factorisation in all).
//! (c) the full model's cost against the element count, 10 to 2000 elements, for 1000 steps of
//!     the spin-up (every step refactors: the worst case);
//! (d) the geometrically nonlinear (corotational) model of the 30 s spin-up, 20 elements, end to end;
//! (f) the eigenvalues of the Coriolis first-order form of `modes` (a general real matrix of
//!     order 600, a 100-element beam at 6 rad/s): faer's against nalgebra's, side by side;
//! (e) a three-armed tree of 22 elements (a 6 m arm of 10, two 3 m branches of 6 at +-90 deg)
//!     against the 22-element chain of (b), full model, integration only: the tree kernel's cost;
//! (g) (a) and (b)'s time loops with 1 % damping, and with damping and gravity: what each costs.
//! (h) `report.html` of the right-angle run (30 s, 3001 samples, full and reduced models, 273
//!     animation frames): writing the page alone, and the run that records the frames and the
//!     section loads against the run of (b) end to end.
//! (i) one factorisation and one solve of the Newmark matrix `S = M + dt^2/4 K` (dt 1e-3) by each
//!     LU: the block elimination, the band LU and faer's sparse LU on the 22-element chain of (b),
//!     the tree of (e), and a wide tree (three 40-element arms: the band holds a whole arm); the
//!     band LU and faer's dense LU on reduced models of 12, 24 and 48 modes (dense).
//! (k) one time step of the 10 m beam at 5 elements, the full linear model against the nonlinear
//!     one (generalized-alpha, rho_inf 0.9), each over the first 2 s of the spin-up at dt 1e-3:
//!     the nonlinear model's cost over the linear one's on the same mesh.
//! (l) a hub body: the two 8 m panels of scenarios/spacecraft_slew.toml (each model, 20 s at dt
//!     1e-3) turned by its bang-bang torque, floating free, by a servo tracking a slew through the
//!     same 58.6 deg in 8 s, and by that slew prescribed: the hub body's cost over the prescribed
//!     motion's.
//! (j) the Cholesky reduction of a symmetric pencil to standard form, `C = L^-1 K L^-T` with
//!     `M = L L^T` (`modes`, the critical speeds, the reduced models' spectra), at orders 60 and
//!     600 (20- and 200-element beams): faer's (kept) against nalgebra's, side by side.

use std::hint::black_box;
use std::ops::ControlFlow;
use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexbeam::analysis::simulation::{run, FullModel, ReducedModel};
use flexbeam::model::scenario::{ModelKind, Scenario};
use flexbeam::time::linear::integrate;
use flexbeam::time::scheme::{TimeGrid, TimeScheme};

const SPIN_UP: &str = "[motion]\nprofile = \"spin-up\"\nomega_s = 6.0\nt_s = 15.0\n";

fn scenario(beams: &[(f64, f64, usize)], simulation: &str) -> Scenario {
    scenario_with_motion(beams, SPIN_UP, simulation)
}

fn scenario_with_motion(beams: &[(f64, f64, usize)], motion: &str, simulation: &str) -> Scenario {
    let mut text = String::new();
    for (l, a, n) in beams {
        text += &format!("[[beam]]\nlength = {l:?}\nangle_deg = {a:?}\nelements = {n}\n\n");
    }
    text += motion;
    text += &format!("[simulation]\n{simulation}\n");
    Scenario::from_toml(&text, Path::new("bench.toml"), "bench").expect("valid bench scenario")
}

fn grid(s: &Scenario) -> TimeGrid {
    TimeGrid { dt: s.simulation.dt, steps: s.simulation.steps, sample_every: s.output.sample_every }
}

fn integration_only(c: &mut Criterion, name: &str, s: &Scenario, reduced: bool) {
    let full = FullModel::build(s).unwrap();
    let system = if reduced { ReducedModel::build(s, &full).unwrap().system } else { full.system.clone() };
    c.bench_function(name, |b| {
        b.iter(|| {
            integrate(black_box(&system), &s.motion, grid(s), TimeScheme::AVERAGE_ACCELERATION, |sample| {
                black_box(sample.q);
                ControlFlow::Continue(())
            })
            .unwrap()
        })
    });
}

fn reduced_spin_up(c: &mut Criterion) {
    let s = scenario(&[(10.0, 0.0, 20)], "models = [\"reduced\"]\nmodes = 3");
    integration_only(c, "a_reduced_3_modes_30s/integration", &s, true);
    c.bench_function("a_reduced_3_modes_30s/end_to_end", |b| b.iter(|| run(black_box(&s), &mut |_, _| {}).unwrap()));
}

fn full_right_angle(c: &mut Criterion) {
    let coarse = scenario(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], "models = [\"full\"]");
    integration_only(c, "b_full_right_angle_20_2/integration", &coarse, false);
    let right_angle = [(10.0, 0.0, 20), (1.0, -90.0, 2)];
    let spin_up_half = scenario(&right_angle, "t_end = 15.0\nmodels = [\"full\"]");
    integration_only(c, "b_full_right_angle_20_2/integration_first_15s_spin_up", &spin_up_half, false);
    let steady = scenario_with_motion(
        &right_angle,
        "[motion]\nprofile = \"constant\"\nomega_s = 6.0\n",
        "t_end = 15.0\nmodels = [\"full\"]",
    );
    integration_only(c, "b_full_right_angle_20_2/integration_15s_steady_spin", &steady, false);
    c.bench_function("b_full_right_angle_20_2/end_to_end", |b| {
        b.iter(|| run(black_box(&coarse), &mut |_, _| {}).unwrap())
    });
    let fine = scenario(&[(10.0, 0.0, 200), (1.0, -90.0, 20)], "models = [\"full\"]");
    let mut group = c.benchmark_group("b_full_right_angle_200_20");
    group.sample_size(10);
    group.bench_function("end_to_end", |b| b.iter(|| run(black_box(&fine), &mut |_, _| {}).unwrap()));
    group.finish();
}

/// (g) The time loops of (a) and (b) with 1 % damping (`C_d = alpha M + beta K` in S and on the
/// right-hand side), against the undamped rows of the same run; then with gravity too, which in
/// a spinning hub frame turns: two more time-varying terms `c_1 K_G1 + c_2 K_G2` in S(t).
fn damped(c: &mut Criterion) {
    for (group, environment) in [
        ("g_damped", "[damping]\nratio = 0.01\n"),
        ("g_damped_gravity", "[damping]\nratio = 0.01\n[environment]\ngravity = [0.0, -9.81]\n"),
    ] {
        let motion = format!("{SPIN_UP}{environment}");
        let reduced = scenario_with_motion(&[(10.0, 0.0, 20)], &motion, "models = [\"reduced\"]\nmodes = 3");
        integration_only(c, &format!("{group}/reduced_3_modes_30s_integration"), &reduced, true);
        let full = scenario_with_motion(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], &motion, "models = [\"full\"]");
        integration_only(c, &format!("{group}/full_right_angle_20_2_integration"), &full, false);
    }
}

fn full_scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("c_full_1000_spin_up_steps");
    group.sample_size(10);
    for elements in [10, 20, 50, 100, 200, 500, 1000, 2000] {
        let s = scenario(&[(10.0, 0.0, elements)], "t_end = 1.0\nmodels = [\"full\"]");
        let full = FullModel::build(&s).unwrap();
        group.bench_with_input(BenchmarkId::from_parameter(elements), &full, |b, full| {
            b.iter(|| {
                integrate(&full.system, &s.motion, grid(&s), TimeScheme::AVERAGE_ACCELERATION, |_| {
                    ControlFlow::Continue(())
                })
                .unwrap()
            })
        });
    }
    group.finish();
}

fn nonlinear_spin_up(c: &mut Criterion) {
    let s = scenario(&[(10.0, 0.0, 20)], "models = [\"nonlinear\"]");
    let mut group = c.benchmark_group("d_nonlinear_10m_20_el_30s");
    group.sample_size(10);
    group.bench_function("end_to_end", |b| b.iter(|| run(black_box(&s), &mut |_, _| {}).unwrap()));
    group.finish();
}

fn step_costs(c: &mut Criterion) {
    use flexbeam::fe::nonlinear::NonlinearModel;
    let s = scenario(&[(10.0, 0.0, 5)], "t_end = 2.0\nmodels = [\"full\", \"nonlinear\"]");
    let full = FullModel::build(&s).unwrap();
    let nonlinear = NonlinearModel::new(&full.structure);
    let scheme = TimeScheme::generalized_alpha(0.9);
    let q0 = vec![0.0; nonlinear.dofs()];
    let mut group = c.benchmark_group("k_step_10m_5_el_2000_steps");
    group.bench_function("full", |b| {
        b.iter(|| {
            integrate(black_box(&full.system), &s.motion, grid(&s), TimeScheme::AVERAGE_ACCELERATION, |_| {
                ControlFlow::Continue(())
            })
            .unwrap()
        })
    });
    group.bench_function("nonlinear", |b| {
        b.iter(|| {
            flexbeam::time::nonlinear::integrate(black_box(&nonlinear), &s.motion, grid(&s), scheme, &q0, |_| {
                ControlFlow::Continue(())
            })
            .unwrap()
        })
    });
    group.finish();
}

fn hub_body(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/spacecraft_slew.toml");
    let torque = Scenario::from_file(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let motion = text.find("[hub]").zip(text.find("[simulation]")).expect("a [hub] before [simulation]");
    let with_motion = |motion_keys: &str| {
        let text = format!("{}{motion_keys}\n{}", &text[..motion.0], &text[motion.1..]);
        Scenario::from_toml(&text, &path, "bench").unwrap()
    };
    let slew = "profile = \"slew\"\nangle_deg = 58.58\nt_s = 8.0\n";
    let prescribed = with_motion(&format!("[motion]\n{slew}"));
    let servo = with_motion(&format!(
        "[hub]\ninertia = 200.0\n[motion]\nprofile = \"servo\"\nkp = 5000.0\nkd = 2000.0\n[motion.reference]\n{slew}"
    ));
    let floating = with_motion(
        "[hub]\ninertia = 200.0\npivot = \"free\"\nmass = 150.0\n[motion]\nprofile = \"torque\"\n\
         torque_steps = [[0.0, 50.0], [4.0, -50.0], [8.0, 0.0]]",
    );
    let mut group = c.benchmark_group("l_hub_body_two_panels_20s");
    group.sample_size(10);
    for kind in [ModelKind::Nonlinear, ModelKind::Full, ModelKind::Reduced] {
        for (name, s) in
            [("prescribed_slew", &prescribed), ("torque", &torque), ("torque_floating", &floating), ("servo", &servo)]
        {
            let s = s.with_models(&[kind]);
            group.bench_function(format!("{}/{name}", kind.name()), |b| {
                b.iter(|| run(black_box(&s), &mut |_, _| {}).unwrap())
            });
        }
    }
    group.finish();
}

fn full_tree(c: &mut Criterion) {
    let text = "[[beam]]\nname = \"arm\"\nlength = 6.0\nangle_deg = 0.0\nelements = 10\n\n\
                [[beam]]\nfrom = \"arm\"\nlength = 3.0\nangle_deg = 90.0\nelements = 6\n\n\
                [[beam]]\nfrom = \"arm\"\nlength = 3.0\nangle_deg = -90.0\nelements = 6\n\n";
    let tree = Scenario::from_toml(
        &format!("{text}{SPIN_UP}[simulation]\nmodels = [\"full\"]\n"),
        Path::new("bench.toml"),
        "bench",
    )
    .unwrap();
    integration_only(c, "e_full_tree_10_6_6/integration", &tree, false);
    let chain = scenario(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], "models = [\"full\"]");
    integration_only(c, "e_full_chain_20_2/integration", &chain, false);
}

fn coriolis_eigenvalues(c: &mut Criterion) {
    // The matrix `modes` hands the general eigensolver: A = [[0, S], [-S, -C]] in the
    // M-orthonormal modes of K_eff (vibration::spectrum), built here the same way.
    let s = scenario(&[(10.0, 0.0, 100)], "models = [\"full\"]");
    let full = FullModel::build(&s).unwrap();
    let sys = &full.system;
    let mut k = sys.stiffness.clone();
    sys.effective_stiffness(&flexbeam::model::motion::PerTerm([0.0, 0.0, 0.0, 36.0]), &mut k);
    let modes = flexbeam::solve::linalg::symmetric_pencil_eigen(&k.to_dense(), &sys.mass.to_dense()).unwrap();
    let n = modes.values.len();
    let coriolis = modes.vectors.transpose() * sys.gyroscopic.to_dense() * &modes.vectors * 12.0;
    let mut a = nalgebra::DMatrix::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        let root = modes.values[i].abs().sqrt();
        a[(i, n + i)] = root;
        a[(n + i, i)] = -modes.values[i].signum() * root;
    }
    a.view_mut((n, n), (n, n)).copy_from(&(-coriolis));
    let mut group = c.benchmark_group("f_coriolis_eigenvalues_600");
    group.sample_size(10);
    group.bench_function("faer", |b| b.iter(|| flexbeam::solve::linalg::eigenvalues(black_box(&a)).unwrap()));
    group.bench_function("nalgebra", |b| b.iter(|| black_box(&a).complex_eigenvalues()));
    group.finish();
}

fn report_page(c: &mut Criterion) {
    let mut s = scenario(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], "models = [\"full\", \"reduced\"]\nmodes = 3");
    s.output.shape_every = Some(flexbeam_cli::html::frame_stride(s.samples()));
    let result = run(&s, &mut |_, _| {}).unwrap();
    let summary = flexbeam::output::summary(&s, &result);
    let dir = tempfile::tempdir().unwrap();
    c.bench_function("h_report_right_angle/write_page", |b| {
        b.iter(|| flexbeam_cli::html::write_report(dir.path(), black_box(&s), &result, &summary).unwrap())
    });
    c.bench_function("h_report_right_angle/run_recording_frames", |b| {
        b.iter(|| run(black_box(&s), &mut |_, _| {}).unwrap())
    });
}

/// `S = M + dt^2/4 K` of a model, dt = 1e-3.
fn newmark_matrix(system: &flexbeam::fe::assembly::LinearSystem) -> flexbeam::solve::linalg::BandMatrix {
    let mut a = system.mass.clone();
    a.axpy(0.25e-6, &system.stiffness);
    a
}

fn lu_kernels(c: &mut Criterion) {
    let mut group = c.benchmark_group("i_lu_factor_and_solve");
    lu_of_structures(&mut group);
    lu_of_reduced_models(&mut group);
    group.finish();
}

/// The block, band and sparse LUs on the matrices of a chain and two trees.
fn lu_of_structures(group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>) {
    use flexbeam::solve::linalg::BandLu;
    use flexbeam::solve::solver::{LinearSolver, TreeLu};
    use flexbeam::solve::sparse::SparseLu;
    let tree = |arm: usize, branch: usize| {
        let text = format!(
            "[[beam]]\nname = \"arm\"\nlength = 6.0\nangle_deg = 0.0\nelements = {arm}\n\n[[beam]]\nfrom = \"arm\"\nlength = 3.0\nangle_deg = 90.0\nelements = {branch}\n\n\
             [[beam]]\nfrom = \"arm\"\nlength = 3.0\nangle_deg = -90.0\nelements = {branch}\n\n{SPIN_UP}[simulation]\nmodels = [\"full\"]\n"
        );
        Scenario::from_toml(&text, Path::new("bench.toml"), "bench").unwrap()
    };
    let structures = [
        ("chain_20_2", scenario(&[(10.0, 0.0, 20), (1.0, -90.0, 2)], "models = [\"full\"]")),
        ("tree_10_6_6", tree(10, 6)),
        ("tree_40_40_40", tree(40, 40)),
    ];
    for (name, s) in &structures {
        let a = newmark_matrix(&FullModel::build(s).unwrap().system);
        let rhs: Vec<f64> = (0..a.order()).map(|i| 1.0 + (i as f64).sin()).collect();
        let mut block = TreeLu::new(&a);
        assert!(block.is_block());
        let mut band = BandLu::new(&a);
        let mut sparse = SparseLu::new(&a);
        let mut x = rhs.clone();
        group.bench_function(BenchmarkId::new("block", name), |b| {
            b.iter(|| {
                block.factor(black_box(&a)).unwrap();
                x.copy_from_slice(&rhs);
                block.solve_in_place(&mut x)
            })
        });
        group.bench_function(BenchmarkId::new("band", name), |b| {
            b.iter(|| {
                band.factor(black_box(&a)).unwrap();
                x.copy_from_slice(&rhs);
                band.solve_in_place(&mut x)
            })
        });
        group.bench_function(BenchmarkId::new("faer_sparse", name), |b| {
            b.iter(|| {
                sparse.factor(black_box(&a)).unwrap();
                x.copy_from_slice(&rhs);
                sparse.solve_in_place(&mut x)
            })
        });
    }
}

/// The band LU against faer's dense LU on the dense matrices of reduced models.
fn lu_of_reduced_models(group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>) {
    use flexbeam::solve::linalg::BandLu;
    for modes in [12, 24, 48] {
        let s = scenario(&[(10.0, 0.0, 40)], &format!("models = [\"reduced\"]\nmodes = {modes}"));
        let full = FullModel::build(&s).unwrap();
        let a = newmark_matrix(&ReducedModel::build(&s, &full).unwrap().system);
        let n = a.order();
        let rhs: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64).sin()).collect();
        let mut band = BandLu::new(&a);
        let mut x = rhs.clone();
        group.bench_function(BenchmarkId::new("band", format!("reduced_{n}")), |b| {
            b.iter(|| {
                band.factor(black_box(&a)).unwrap();
                x.copy_from_slice(&rhs);
                band.solve_in_place(&mut x)
            })
        });
        let dense = a.to_dense();
        let mut lu = faer::Mat::<f64>::zeros(n, n);
        let (mut perm, mut perm_inv) = (vec![0usize; n], vec![0usize; n]);
        use faer::linalg::lu::partial_pivoting::{factor, solve};
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, faer::Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 1, faer::Par::Seq));
        let mut work = faer::dyn_stack::MemBuffer::new(req);
        group.bench_function(BenchmarkId::new("faer_dense", format!("reduced_{n}")), |b| {
            b.iter(|| {
                for j in 0..n {
                    for i in 0..n {
                        lu[(i, j)] = dense[(i, j)];
                    }
                }
                let stack = faer::dyn_stack::MemStack::new(&mut work);
                let (_, p) = factor::lu_in_place(
                    lu.as_mut(),
                    &mut perm,
                    &mut perm_inv,
                    faer::Par::Seq,
                    stack,
                    Default::default(),
                );
                x.copy_from_slice(&rhs);
                let rhs = faer::MatMut::from_column_major_slice_mut(&mut x, n, 1);
                solve::solve_in_place(
                    lu.as_ref(),
                    lu.as_ref(),
                    p,
                    rhs,
                    faer::Par::Seq,
                    faer::dyn_stack::MemStack::new(&mut work),
                );
            })
        });
    }
}

fn cholesky_reduction(c: &mut Criterion) {
    let mut group = c.benchmark_group("j_cholesky_reduction");
    group.sample_size(10);
    for elements in [20, 200] {
        let s = scenario(&[(10.0, 0.0, elements)], "models = [\"full\"]");
        let system = FullModel::build(&s).unwrap().system;
        let (k, m) = (system.stiffness.to_dense(), system.mass.to_dense());
        let n = k.nrows();
        group.bench_function(BenchmarkId::new("faer", n), |b| {
            b.iter(|| flexbeam::solve::linalg::CholeskyReduction::new(black_box(&k), &m).unwrap().c)
        });
        group.bench_function(BenchmarkId::new("nalgebra", n), |b| {
            b.iter(|| {
                let l = black_box(&m).clone().cholesky().unwrap().l();
                let x = l.solve_lower_triangular(&k).unwrap();
                let c = l.solve_lower_triangular(&x.transpose()).unwrap();
                (&c + c.transpose()) * 0.5
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    reduced_spin_up,
    full_right_angle,
    damped,
    full_scaling,
    nonlinear_spin_up,
    step_costs,
    hub_body,
    full_tree,
    coriolis_eigenvalues,
    report_page,
    lu_kernels,
    cholesky_reduction
);
criterion_main!(benches);
