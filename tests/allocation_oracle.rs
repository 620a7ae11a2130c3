//! Allocation against independent solvers on hard cases: demands far outside the
//! attainable set, γ from 1 to 1e10, an ill-conditioned B, asymmetric limits and active rate
//! limits.
//!
//! - `wls` is checked by its own optimality conditions, computed here from A, the weights,
//!   γ', u_p and the box (not by the solver's code), and against Clarabel's interior-point
//!   solution of the same QP: our objective is never above Clarabel's (beyond Clarabel's
//!   own accuracy) and, where Clarabel's answer is accurate, the commands agree.
//! - The attainability verdict of every method is checked against `microlp`'s λ* of the
//!   same linear program.
//! - Every method's command is checked against the box by the allocator before the answer
//!   exists (a step outside is an error, so `unwrap` fails), and again here.

use crate::common::{allocator_with, fixture_bytes};

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use microlp::{ComparisonOp, OptimizationDirection, Problem};
use mixlogic::wire::parse::parse_checked;
use mixlogic::wire::request::AllocateRequest;
use mixlogic_core::allocation::problem::AllocationProblem;
use mixlogic_core::allocation::tolerances::{
    ATTAINABLE_SCALE_SLACK, WLS_FLOOR_MARGIN, WLS_FREE_GRADIENT_LIMIT, WLS_KKT_RELATIVE,
};
use mixlogic_core::allocation::{
    Allocation, AllocationOptions, Allocator, GammaScaling, Method, Setting,
};
use mixlogic_core::dof::{Dof, DofSet};
use mixlogic_core::effectiveness::{
    Bounds, CommandLimits, Effectiveness, EffectorRef, Output, OutputKind,
};
use serde_json::{Value, json};

/// Our objective may exceed that of Clarabel's answer by at most this, relative to it: at
/// the optimum it cannot exceed it at all, since Clarabel's answer (held in the box) is
/// admissible; this is the rounding of evaluating both.
const OBJECTIVE_AGREEMENT: f64 = 1e-12;
/// Rounding in evaluating the objective, relative to its value: the slack of the strong
/// convexity check below.
const OBJECTIVE_ROUNDING: f64 = 1e-12;
/// λ* of `microlp` and of the allocator agree to this, relative: `microlp` meets its rows
/// and bounds only to 1e-7 absolute (seen on `reentry_6dof`: u = −1.0000001), which lets
/// its λ* exceed the exact one by up to about 1e-5 relative on these vehicles.
const SCALE_AGREEMENT: f64 = 2e-5;

/// One allocation problem: an allocator and the setting of one call.
struct Case {
    name: String,
    allocator: Allocator,
    setting: Setting,
    demand: Vec<f64>,
}

/// A vehicle whose roll comes from two jets that only push, beside three gimballed engines.
fn jets_request() -> Value {
    let engine = |name: &str, position: [f64; 3], gimbal: Value| json!({"name": name, "thrust": 10000.0, "position": position, "gimbal": gimbal});
    let double = json!({"kind": "double", "max_pitch_deg": 5.0, "max_yaw_deg": 5.0});
    let jet = |name: &str, y: f64| {
        json!({"name": name, "thrust": 200.0, "position": [-5.0, y, 0.0], "elevation_deg": 90.0,
               "throttle": {"max_fraction": 1.0, "min_fraction": 0.0}})
    };
    json!({
        "dofs": ["roll", "pitch", "yaw"],
        "vehicle": {
            "mass": 1000.0,
            "cg": [0.0, 0.0, 0.0],
            "inertia": {"ixx": 1e4, "iyy": 5e4, "izz": 5e4},
            "engines": [
                engine("Centre-A", [-10.0, 0.0, 0.0], double.clone()),
                engine("Centre-B", [-12.0, 0.0, 0.0], double),
                engine("Roller", [-10.0, 5.0, 0.0],
                       json!({"kind": "single", "max_pitch_deg": 5.0, "max_yaw_deg": 0.0})),
                jet("Jet-L", -2.0),
                jet("Jet-R", 2.0),
            ]
        }
    })
}

/// An allocate request for fixture `fixture` with `changes` merged into it, checked.
fn checked(fixture: &str, changes: Value) -> AllocationProblem {
    let mut request: Value = serde_json::from_slice(&fixture_bytes(fixture)).expect("json");
    let object = request.as_object_mut().expect("object");
    object.remove("name");
    object.remove("title");
    for (key, value) in changes.as_object().expect("changes") {
        object.insert(key.clone(), value.clone());
    }
    if !object.contains_key("demands") {
        let m = object["dofs"].as_array().expect("dofs").len();
        object.insert("demands".into(), json!([vec![0.0; m]]));
    }
    parse_checked::<AllocateRequest>(request.to_string().as_bytes())
        .unwrap_or_else(|e| panic!("{fixture}: {e:?}"))
}

/// The cases of a checked request: one per demand, the settings of `allocate` (rate limits
/// from `previous` for every demand, not chained, so each case stands alone).
fn cases_of(label: &str, problem: &AllocationProblem) -> Vec<Case> {
    let effectiveness = problem.problem.plant.effectiveness(problem.problem.dofs);
    let allocator = allocator_with(effectiveness, &problem.options);
    let position = allocator.position_setting().clone();
    let setting = match &problem.rate_limits {
        None => Setting {
            preferred: problem.preferred.clone(),
            ..position
        },
        Some(rates) => Setting {
            limits: position.limits.rate_limited(&rates.previous, &rates.step),
            preferred: problem.preferred.clone(),
            reference: rates.previous.clone(),
        },
    };
    problem
        .problem
        .demands
        .iter()
        .enumerate()
        .map(|(index, demand)| Case {
            name: format!("{label} #{index}"),
            allocator: allocator.clone(),
            setting: setting.clone(),
            demand: demand.clone(),
        })
        .collect()
}

/// Demands far outside the attainable set and near its boundary for a fixture: each axis at
/// `factor` times its linear limit, and every axis at once.
fn far_demands(fixture: &str, factors: &[f64]) -> Vec<Vec<f64>> {
    let problem = checked(fixture, json!({}));
    let effectiveness = problem.problem.plant.effectiveness(problem.problem.dofs);
    let allocator = allocator_with(effectiveness, &AllocationOptions::default());
    let limits = &allocator.reconfiguration().diagnostics.max_demand;
    let m = limits.len();
    let mut demands = Vec::new();
    for &factor in factors {
        demands.push(
            limits
                .iter()
                .enumerate()
                .map(|(j, limit)| factor * limit * if j % 2 == 0 { 1.0 } else { -0.6 })
                .collect(),
        );
        let j = demands.len() % m;
        demands.push(
            (0..m)
                .map(|i| if i == j { factor * limits[i] } else { 0.0 })
                .collect(),
        );
    }
    demands
}

/// A small, ill-conditioned B (condition number about 1e5): two nearly parallel columns
/// carry most of the authority, and two one-sided outputs (0 to 1).
fn ill_conditioned(gamma: f64, scaling: GammaScaling) -> Allocator {
    let columns: [[f64; 3]; 6] = [
        [1.0, 0.5, 0.0],
        [1.0, 0.5 + 1e-5, 1e-5],
        [0.0, 1.0, 0.2],
        [0.3, -0.2, 1.0],
        [0.0, 0.0, 0.4],
        [0.5, 0.0, 0.0],
    ];
    let dofs = DofSet::new(&[Dof::Roll, Dof::Pitch, Dof::Yaw]).expect("dofs");
    let outputs = (0..columns.len())
        .map(|i| {
            let bounds = if i >= 4 {
                Bounds {
                    lower: 0.0,
                    upper: 1.0,
                }
            } else {
                Bounds::SYMMETRIC
            };
            Output {
                kind: OutputKind::Surface,
                effector: EffectorRef::Surface(i),
                effector_name: format!("B{i}").into(),
                max: 1.0,
                bounds,
                limits: CommandLimits {
                    min: bounds.lower,
                    max: bounds.upper,
                },
                unit: None,
            }
        })
        .collect();
    let effectiveness = Effectiveness {
        dofs,
        outputs,
        matrix: faer::Mat::from_fn(3, columns.len(), |row, column| columns[column][row]),
    };
    allocator_with(
        effectiveness,
        &AllocationOptions {
            wls_gamma: gamma,
            wls_gamma_scaling: scaling,
            wls_max_iterations: 1000,
            ..AllocationOptions::default()
        },
    )
}

/// Every hard case.
fn hard_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    // A demand far outside the attainable set, on which an active set that keeps bounds
    // with multipliers of the wrong sign stops short of the optimum.
    let far_outside = json!([[
        -0.288257216974324,
        0.003791831011384284,
        -0.11258494290275675,
        25.993237402309575,
        -0.1241776058676845,
        -1.1556162005613506
    ]]);
    cases.extend(cases_of(
        "multi_boost_6dof far outside",
        &checked(
            "multi_boost_6dof",
            json!({"method": "wls", "demands": far_outside}),
        ),
    ));
    for gamma in [1.0, 1e2, 1e4, 1e6, 1e8, 1e10] {
        for fixture in ["multi_boost_6dof", "shuttle_ascent_3rot", "reentry_6dof"] {
            let demands = far_demands(fixture, &[0.9, 3.0, 30.0]);
            cases.extend(cases_of(
                &format!("{fixture} γ {gamma:e}"),
                &checked(
                    fixture,
                    json!({"method": "wls", "demands": demands, "options": {"wls_gamma": gamma, "wls_max_iterations": 1000}}),
                ),
            ));
        }
    }
    // Asymmetric limits: the boosters' throttles push only, with a preferred command.
    let mut asymmetric: Value =
        serde_json::from_slice(&fixture_bytes("multi_boost_6dof")).expect("json");
    for engine in asymmetric["vehicle"]["engines"]
        .as_array_mut()
        .expect("engines")
    {
        if engine.get("throttle").is_some() {
            engine["throttle"]["min_fraction"] = json!(0.0);
        }
    }
    let outputs = 24;
    let preferred: Vec<f64> = (0..outputs)
        .map(|i| {
            if i < 18 {
                0.01 * (i as f64 - 9.0).to_radians()
            } else {
                0.1
            }
        })
        .collect();
    let demands = far_demands("multi_boost_6dof", &[0.5, 2.0, 10.0]);
    cases.extend(cases_of(
        "multi_boost_6dof asymmetric",
        &checked(
            "multi_boost_6dof",
            json!({"method": "wls", "vehicle": asymmetric["vehicle"], "demands": demands, "u_preferred": preferred}),
        ),
    ));
    // Active rate limits: from a previous command, each output may move 2 %/s of its range
    // over 0.5 s.
    let problem = checked("multi_boost_6dof", json!({}));
    let plain = allocator_with(
        problem.problem.plant.effectiveness(problem.problem.dofs),
        &AllocationOptions::default(),
    );
    let outputs = &plain.effectiveness().outputs;
    let previous: Vec<f64> = outputs
        .iter()
        .enumerate()
        .map(|(i, output)| 0.3 * output.max * ((i as f64) * 0.7).sin())
        .collect();
    let rates: Vec<f64> = outputs.iter().map(|output| 0.02 * output.max).collect();
    cases.extend(cases_of(
        "multi_boost_6dof rate limited",
        &checked(
            "multi_boost_6dof",
            json!({"demands": demands, "previous": previous, "rate_limits": rates, "dt": 0.5}),
        ),
    ));
    // Jets that only push, rate-limited gimbals: the box holds the gimbals near 0.
    let mut jets = jets_request();
    jets["demands"] = json!([[0.3, 0.2, 0.0], [-0.3, 0.1, 0.05], [2.0, -1.0, 0.5]]);
    jets["previous"] = json!([0, 0, 0, 0, 0, 0, 0]);
    jets["rate_limits"] = json!([0.05, 0.05, 0.05, 0.05, 0.05, 2.0, 2.0]);
    jets["dt"] = json!(0.5);
    cases.extend(cases_of(
        "jets rate limited",
        &parse_checked::<AllocateRequest>(jets.to_string().as_bytes()).expect("valid"),
    ));
    // The quadrotor of Paparazzi's wls_alloc test in QCAT's form: rotor commands 0..9600,
    // Wu = I on them, so weights 1 and γ/9600² on normalized commands.
    let rotors: Vec<Value> = (1..=4)
        .map(|i| json!({"name": format!("M{i}"), "min": 0.0, "max": 9600.0}))
        .collect();
    let quadrotor = json!({
        "dofs": ["roll", "pitch", "yaw", "az"],
        "effectiveness": {"matrix": [
            [0.0200, -0.0200, -0.0200, 0.0200],
            [0.0140, 0.0140, -0.0140, -0.0140],
            [0.0610, -0.0610, 0.0610, -0.0610],
            [-0.0004, -0.0004, -0.0004, -0.0004]
        ], "outputs": rotors},
        "method": "wls",
        "demands": [[-0.001818, -2.349125, -0.110446, -0.0], [0.5, -0.3, 0.2, -2.0]],
        "options": {
            "dof_weights": {"roll": 1000.0, "pitch": 1000.0, "yaw": 1.0, "az": 100.0},
            "wls_gamma": 1e4 / (9600.0 * 9600.0),
            "wls_gamma_scaling": "as_given",
        },
    });
    cases.extend(cases_of(
        "Paparazzi quadrotor",
        &parse_checked::<AllocateRequest>(quadrotor.to_string().as_bytes()).expect("valid"),
    ));
    // QCAT's γ as given, on an ill-conditioned B.
    for gamma in [1.0, 1e3, 1e6, 1e10] {
        let allocator = ill_conditioned(gamma, GammaScaling::AsGiven);
        for demand in [[0.5, 0.2, -0.1], [3.0, -2.0, 1.0], [50.0, 40.0, -30.0]] {
            cases.push(Case {
                name: format!("ill-conditioned γ {gamma:e} {demand:?}"),
                setting: allocator.position_setting().clone(),
                allocator: allocator.clone(),
                demand: demand.to_vec(),
            });
        }
    }
    cases
}

/// The QP of a case over its free outputs: min ‖Wu(u − up)‖² + γ'‖Wv(A·u − r)‖² in the box.
struct Qp {
    /// A_F, m rows of k values.
    a: Vec<Vec<f64>>,
    r: Vec<f64>,
    /// w per free output (Wu² diagonal).
    w: Vec<f64>,
    /// Wv diagonal.
    wv: Vec<f64>,
    up: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    gamma: f64,
}

impl Qp {
    fn of(case: &Case) -> Self {
        let allocator = &case.allocator;
        let free = allocator.free_outputs();
        let a = &allocator.effectiveness().matrix;
        let m = a.nrows();
        let disturbance = &allocator.reconfiguration().disturbance;
        let weights = allocator.weights().effector_weights();
        Qp {
            a: (0..m)
                .map(|j| free.iter().map(|&i| a[(j, i)]).collect())
                .collect(),
            r: case
                .demand
                .iter()
                .zip(disturbance)
                .map(|(d, s)| d - s)
                .collect(),
            w: free.iter().map(|&i| weights[i]).collect(),
            wv: allocator.weights().dof_weights().to_vec(),
            up: free.iter().map(|&i| case.setting.preferred[i]).collect(),
            lower: free
                .iter()
                .map(|&i| case.setting.limits.lower()[i])
                .collect(),
            upper: free
                .iter()
                .map(|&i| case.setting.limits.upper()[i])
                .collect(),
            gamma: allocator.wls_gamma_effective(),
        }
    }

    fn k(&self) -> usize {
        self.w.len()
    }

    fn residual(&self, u: &[f64]) -> Vec<f64> {
        self.a
            .iter()
            .zip(&self.r)
            .map(|(row, r)| row.iter().zip(u).map(|(a, u)| a * u).sum::<f64>() - r)
            .collect()
    }

    fn objective(&self, u: &[f64]) -> f64 {
        let effort: f64 = (0..self.k())
            .map(|i| self.w[i] * (u[i] - self.up[i]).powi(2))
            .sum();
        let error: f64 = self
            .residual(u)
            .iter()
            .zip(&self.wv)
            .map(|(e, wv)| (wv * e).powi(2))
            .sum();
        effort + self.gamma * error
    }

    /// The largest relative KKT violation of `u`: with g_i = ∂f/∂u_i / 2 =
    /// w_i(u_i − up_i) + γ'·Σ_j a_ji·wv_j²·e_j and s_i = ‖column i of the stacked matrix‖ ·
    /// (‖stacked right-hand side‖ + ‖stacked matrix · u‖), a free output needs
    /// |g_i| ≤ τ·s_i, one at its upper bound g_i ≤ τ·s_i, one at its lower bound
    /// g_i ≥ −τ·s_i. Primal feasibility is checked separately.
    fn kkt_violation(&self, u: &[f64]) -> f64 {
        let e = self.residual(u);
        let k = self.k();
        // ‖b_ls‖ and ‖A_ls·u‖ of the stacked problem [√γ'·Wv·A; Wu]·u ≈ [√γ'·Wv·r; Wu·up].
        let weighted = |values: &[f64]| -> f64 {
            values
                .iter()
                .zip(&self.wv)
                .map(|(v, wv)| self.gamma * (wv * v).powi(2))
                .sum()
        };
        let produced: Vec<f64> = e.iter().zip(&self.r).map(|(e, r)| e + r).collect();
        let effort =
            |values: &[f64]| -> f64 { values.iter().zip(&self.w).map(|(v, w)| w * v * v).sum() };
        let sizes = (weighted(&self.r) + effort(&self.up)).sqrt()
            + (weighted(&produced) + effort(u)).sqrt();
        let mut worst: f64 = 0.0;
        for i in 0..k {
            let mut g = self.w[i] * (u[i] - self.up[i]);
            let mut column = self.w[i];
            for j in 0..self.a.len() {
                let factor = self.gamma * self.a[j][i] * self.wv[j] * self.wv[j];
                g += factor * e[j];
                column += self.gamma * (self.wv[j] * self.a[j][i]).powi(2);
            }
            let s = column.sqrt() * sizes;
            if s == 0.0 {
                continue;
            }
            let at_lower = u[i] <= self.lower[i];
            let at_upper = u[i] >= self.upper[i];
            let violation = match (at_lower, at_upper) {
                (true, true) => 0.0,
                (true, false) => (-g).max(0.0),
                (false, true) => g.max(0.0),
                (false, false) => g.abs(),
            };
            worst = worst.max(violation / s);
        }
        worst
    }

    /// Clarabel's solution: P = 2(Wu² + γ'·AᵀWv²A) (upper triangle), q = −2(Wu²·up +
    /// γ'·AᵀWv²·r), the box as [I; −I]·u ≤ [upper; −lower].
    fn clarabel(&self) -> (Vec<f64>, SolverStatus) {
        let k = self.k();
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for column in 0..k {
            for row in 0..=column {
                let mut value: f64 = (0..self.a.len())
                    .map(|j| self.a[j][row] * self.a[j][column] * self.wv[j] * self.wv[j])
                    .sum::<f64>()
                    * self.gamma;
                if row == column {
                    value += self.w[row];
                }
                rowval.push(row);
                nzval.push(2.0 * value);
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(k, k, colptr, rowval, nzval);
        let q: Vec<f64> = (0..k)
            .map(|i| {
                -2.0 * (self.w[i] * self.up[i]
                    + self.gamma
                        * (0..self.a.len())
                            .map(|j| self.a[j][i] * self.wv[j] * self.wv[j] * self.r[j])
                            .sum::<f64>())
            })
            .collect();
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for column in 0..k {
            rowval.extend([column, k + column]);
            nzval.extend([1.0, -1.0]);
            colptr.push(rowval.len());
        }
        let box_matrix = CscMatrix::new(2 * k, k, colptr, rowval, nzval);
        let b: Vec<f64> = self
            .upper
            .iter()
            .copied()
            .chain(self.lower.iter().map(|l| -l))
            .collect();
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(500)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .expect("settings");
        let cones = [NonnegativeConeT(2 * k)];
        let mut solver =
            DefaultSolver::new(&p, &q, &box_matrix, &b, &cones, settings).expect("solver");
        solver.solve();
        (solver.solution.x.clone(), solver.solution.status)
    }
}

/// `microlp`'s λ*: maximize λ with A_F·(u − u0) = λ·(r − A_F·u0), lower ≤ u ≤ upper.
fn microlp_scale(qp: &Qp, reference: &[f64]) -> f64 {
    let k = qp.k();
    let mut problem = Problem::new(OptimizationDirection::Maximize);
    let variables: Vec<_> = (0..k)
        .map(|i| problem.add_var(0.0, (qp.lower[i], qp.upper[i])))
        .collect();
    let multiple = problem.add_var(1.0, (0.0, f64::INFINITY));
    for (row, r) in qp.a.iter().zip(&qp.r) {
        let produced: f64 = row.iter().zip(reference).map(|(a, u)| a * u).sum();
        let mut terms: Vec<(microlp::Variable, f64)> = variables
            .iter()
            .zip(row)
            .map(|(&variable, &a)| (variable, a))
            .collect();
        terms.push((multiple, -(r - produced)));
        problem.add_constraint(terms.as_slice(), ComparisonOp::Eq, produced);
    }
    // λ = 0 at u = u0 is feasible, so no solution means an unbounded λ.
    problem
        .solve()
        .expect("microlp solves")
        .into_solution()
        .map_or(f64::INFINITY, |solution| solution.var_value(multiple))
}

fn free_commands(case: &Case, allocation: &Allocation) -> Vec<f64> {
    case.allocator
        .free_outputs()
        .iter()
        .map(|&i| allocation.normalized[i])
        .collect()
}

fn assert_in_box(case: &Case, method: Method, u: &[f64], qp: &Qp) {
    for (i, value) in u.iter().enumerate() {
        assert!(
            *value >= qp.lower[i] && *value <= qp.upper[i],
            "{} {method:?}: output {i} = {value} outside [{}, {}]",
            case.name,
            qp.lower[i],
            qp.upper[i]
        );
    }
}

#[test]
fn wls_meets_its_optimality_conditions_and_the_oracle_on_hard_cases() {
    let cases = hard_cases();
    let mut worst_kkt: f64 = 0.0;
    let mut worst_distance: f64 = 0.0;
    let mut solved = 0;
    let mut worst_case = String::new();
    for case in &cases {
        let qp = Qp::of(case);
        let allocation = case
            .allocator
            .allocate_in(Method::Wls, &case.demand, &case.setting)
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        assert!(allocation.converged, "{}: {allocation:?}", case.name);
        let u = free_commands(case, &allocation);
        assert_in_box(case, Method::Wls, &u, &qp);
        let reported = allocation
            .kkt_residual
            .expect("wls reports its KKT residual");
        assert!(
            reported <= WLS_FREE_GRADIENT_LIMIT,
            "{}: {reported:e}",
            case.name
        );
        // The multipliers are judged against the free gradient's floor (reported), never
        // looser than WLS_FLOOR_MARGIN times it; twice that for the different rounding of
        // this evaluation.
        let independent = qp.kkt_violation(&u);
        if independent > worst_kkt {
            worst_kkt = independent;
            worst_case = format!("{} (γ' {:e}, reported {reported:e})", case.name, qp.gamma);
        }
        let allowed = 2.0 * WLS_FLOOR_MARGIN * reported.max(WLS_KKT_RELATIVE);
        assert!(
            independent <= allowed,
            "{}: KKT violation {independent:e} (reported {reported:e})",
            case.name
        );
        // Every admissible point bounds the optimum from above, so Clarabel's answer, held
        // in the box, is a fair comparison however far its iteration got; its status is
        // counted and reported.
        let (raw, status) = qp.clarabel();
        if status == SolverStatus::Solved {
            solved += 1;
        }
        let oracle: Vec<f64> = raw
            .iter()
            .enumerate()
            .map(|(i, x)| x.clamp(qp.lower[i], qp.upper[i]))
            .collect();
        let (ours, theirs) = (qp.objective(&u), qp.objective(&oracle));
        assert!(
            ours <= theirs + OBJECTIVE_AGREEMENT * theirs.abs().max(1.0),
            "{}: objective {ours} above Clarabel's {theirs}",
            case.name
        );
        // The objective is strongly convex with modulus 2·min w: at the optimum u*,
        // f(v) − f(u*) ≥ min w·‖v − u*‖² for every admissible v. With u = u* this bounds the
        // distance to Clarabel's answer by its excess objective; a u short of the optimum
        // (Clarabel's answer better) breaks it.
        let least_weight = qp.w.iter().copied().fold(f64::INFINITY, f64::min);
        let distance: f64 = u.iter().zip(&oracle).map(|(a, b)| (a - b).powi(2)).sum();
        let excess = theirs - ours;
        assert!(
            least_weight * distance <= excess.max(0.0) + OBJECTIVE_ROUNDING * theirs.abs().max(1.0),
            "{}: ‖u − u_clarabel‖² = {distance:e} but Clarabel's objective exceeds ours by only {excess:e}",
            case.name
        );
        worst_distance = worst_distance.max(distance.sqrt());
    }
    println!(
        "{} hard cases ({solved} solved by Clarabel to its tolerances); worst independent KKT \
         residual {worst_kkt:e} at {worst_case}; largest distance to Clarabel's answer {worst_distance:e}",
        cases.len()
    );
}

#[test]
fn every_method_stays_in_its_box_and_gives_the_oracles_verdict() {
    for case in hard_cases() {
        let qp = Qp::of(&case);
        let reference: Vec<f64> = case
            .allocator
            .free_outputs()
            .iter()
            .map(|&i| case.setting.reference[i])
            .collect();
        let expected = microlp_scale(&qp, &reference);
        for method in Method::ALL {
            let allocation = case
                .allocator
                .allocate_in(method, &case.demand, &case.setting)
                .unwrap_or_else(|e| panic!("{} {method:?}: {e}", case.name));
            assert_in_box(&case, method, &free_commands(&case, &allocation), &qp);
            let scale = allocation.demand_scale.expect("λ* is computed");
            if expected.is_finite() {
                assert!(
                    (scale - expected).abs() <= SCALE_AGREEMENT * expected.max(1.0),
                    "{} {method:?}: λ* {scale} vs microlp {expected}",
                    case.name
                );
            }
            // Away from the verdict's edge, the oracle decides it too.
            if (expected - 1.0).abs() > SCALE_AGREEMENT.max(ATTAINABLE_SCALE_SLACK) {
                assert_eq!(
                    allocation.attainable,
                    Some(expected >= 1.0),
                    "{} {method:?}: λ* {scale}, microlp {expected}",
                    case.name
                );
            }
        }
    }
}

/// The demand that is out of reach by 4e-4 on `reentry_6dof` (its commands would need
/// max |u| = 1.000408): every method says so, whatever the DOFs' units.
#[test]
fn a_demand_just_out_of_reach_is_refused_by_every_method() {
    let problem = checked(
        "reentry_6dof",
        json!({"dofs": ["pitch", "ax", "az"], "demands": [[0.047310579118695024, 3.545643095547449, 0.0]]}),
    );
    let case = cases_of("reentry_6dof pitch ax az", &problem)
        .pop()
        .expect("one case");
    for method in Method::ALL {
        let allocation = case
            .allocator
            .allocate_in(method, &case.demand, &case.setting)
            .expect("allocates");
        assert_eq!(
            allocation.attainable,
            Some(false),
            "{method:?}: {allocation:?}"
        );
        let scale = allocation.demand_scale.expect("λ*");
        assert!(scale < 1.0 - 1e-4 && scale > 0.99, "{method:?}: λ* {scale}");
    }
}

/// Redistribution can stop short of an attainable demand (documented in
/// `allocation::redistributed`): on `shuttle_ascent_3rot` this demand is attainable, `wls`
/// and `direct` meet it, and `redistributed` misses it while saying it was attainable.
#[test]
fn redistribution_can_miss_an_attainable_demand_and_says_so() {
    let problem = checked(
        "shuttle_ascent_3rot",
        json!({"demands": [[0.069629142111766, -0.09078610103297281, 0.08998604137036506]]}),
    );
    let case = cases_of("shuttle_ascent_3rot", &problem)
        .pop()
        .expect("one case");
    let run = |method| {
        case.allocator
            .allocate_in(method, &case.demand, &case.setting)
            .expect("allocates")
    };
    let worst_axis_miss = |allocation: &Allocation| {
        allocation
            .error
            .iter()
            .zip(&case.demand)
            .map(|(e, d)| (e / d).abs())
            .fold(0.0, f64::max)
    };
    for method in [Method::Direct, Method::Wls] {
        let allocation = run(method);
        assert_eq!(allocation.attainable, Some(true), "{method:?}");
        assert!(
            worst_axis_miss(&allocation) < 1e-4,
            "{method:?}: {allocation:?}"
        );
    }
    let redistributed = run(Method::Redistributed);
    assert_eq!(redistributed.attainable, Some(true));
    let miss = worst_axis_miss(&redistributed);
    assert!(miss > 0.01, "redistributed missed by {miss}");
    println!(
        "redistributed misses the attainable demand by {:.1} % on its worst axis",
        100.0 * miss
    );
}

/// A demand on which an active set that keeps bounds with multipliers of the wrong sign
/// stops short (effort 22.06 with 21 saturated outputs): the optimum has effort 18.28 and
/// 16 saturated outputs, with the same achieved accelerations.
#[test]
fn wls_reaches_the_optimum_far_outside_the_attainable_set() {
    let case = hard_cases()
        .into_iter()
        .find(|case| case.name.starts_with("multi_boost_6dof far outside"))
        .expect("the case");
    let allocation = case
        .allocator
        .allocate_in(Method::Wls, &case.demand, &case.setting)
        .expect("allocates");
    let effort: f64 = free_commands(&case, &allocation)
        .iter()
        .map(|u| u * u)
        .sum();
    assert!((effort - 18.28).abs() < 0.01, "effort {effort}");
    assert_eq!(allocation.saturated.len(), 16, "{allocation:?}");
    assert!(allocation.converged);
}

/// An iteration limit that ends `wls` before its optimum is said so: `converged: false`,
/// the KKT residual above the tolerance, and an admissible iterate.
#[test]
fn wls_cut_short_says_so() {
    let problem = checked(
        "multi_boost_6dof",
        json!({"method": "wls", "demands": far_demands("multi_boost_6dof", &[3.0]), "options": {"wls_max_iterations": 2}}),
    );
    for case in cases_of("multi_boost_6dof cut short", &problem) {
        let qp = Qp::of(&case);
        let allocation = case
            .allocator
            .allocate_in(Method::Wls, &case.demand, &case.setting)
            .expect("allocates");
        assert!(!allocation.converged, "{}: {allocation:?}", case.name);
        assert!(
            allocation.kkt_residual.expect("reported") > WLS_KKT_RELATIVE,
            "{}",
            case.name
        );
        assert_in_box(&case, Method::Wls, &free_commands(&case, &allocation), &qp);
    }
}
