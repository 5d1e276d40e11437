//! The tuning behind the servo PID's defaults (`rsddpg_controller::servo`):
//! a search over the gains and the structural options of
//! `rsddpg_controller::ServoPid` on the distribution of the servo task
//! (`tasks/servo.json`), scored by the task's own success metric.
//!
//! - **Tuning set**: [`CASES`] initial states drawn exactly as the
//!   evaluation draws them (`rsddpg_eval::TaskProtocol::monte_carlo_x0`:
//!   x0 = (theta0, omega0, theta_ref), each mid + half·U(−1, 1) from
//!   ChaCha8), but from seed [`SEED`] = 7, which no evaluation uses (they
//!   use 0 and 2027): θ0 ~ U(−1, 1) rad, ω0 = 0, r ~ U(−1, 1) rad. A second
//!   set of [`VALIDATION_CASES`] from seed [`VALIDATION_SEED`] only checks
//!   that the choice generalises; it does not select anything.
//! - **Episode**: the default plant driven directly (`servo_motor::model`,
//!   the FMU's code: the FMU is this model behind the C ABI) from θ0 at
//!   rest, the PID on the task's observation (e = r − θ, ω; no sensor
//!   noise), dt = 0.01 s, 3 s (300 steps), the settling time on |θ − r| at
//!   the 301 samples: the first sample after which it stays within
//!   max(0.02·|θ0 − r|, 0.005) rad, as `rsddpg_task::settling_time_dt`.
//! - **Score**: the success rate (settled within 1.0 s), then the median
//!   settling time (never settled = +∞), then the mean settling time (a
//!   finer tie-break than the median's 10 ms grid).
//! - **Search**: a grid over kp, kd, ki, the dead-zone compensation and
//!   the anti-windup scheme; then, for each structural variant (compensation
//!   × anti-windup), a pattern search on (kp, kd, ki) from its best grid
//!   point (lattice steps halved twice). The best refined variant is the
//!   choice.
//! - **Also printed**: for each variant's refined gains, the 1 rad step
//!   from rest the servo crate's `tests/pid.rs` checks through the FMU (2 s:
//!   2 % settling time, overshoot, final error), and the same for the
//!   current defaults and the earlier single-step tuning.
//!
//! `cargo run --release -p rsddpg-servo-fmu --example tune_pid` (≈ 12 min
//! of CPU, spread over every core).

use std::cmp::Ordering;
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};
use std::sync::Mutex;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rsddpg_controller::{AntiWindup, Controller, ServoPid};
use servo_motor::model::{Model, Params};

/// The tuning set's seed (no evaluation uses it).
const SEED: u64 = 7;
/// The tuning set's size.
const CASES: usize = 300;
/// The validation set's seed.
const VALIDATION_SEED: u64 = 8;
/// The validation set's size.
const VALIDATION_CASES: usize = 1000;
/// The task's step, s.
const DT: f64 = 0.01;
/// The task's episode, in steps (3 s).
const STEPS: usize = 300;
/// The task's settling floor, rad.
const FLOOR: f64 = 0.005;
/// The task's success time, s.
const SUCCESS_TIME: f64 = 1.0;

/// One episode's start: θ0 and the setpoint r.
#[derive(Debug, Clone, Copy)]
struct Case {
    theta0: f64,
    r: f64,
}

/// `n` cases drawn as the evaluation draws the servo task's x0 from `seed`.
fn draws(seed: u64, n: usize) -> Vec<Case> {
    // tasks/servo.json's x0: theta0, omega0, then the drawn setpoint.
    let ranges = [[-1.0, 1.0], [0.0, 0.0], [-1.0_f64, 1.0]];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let x = ranges.map(|[lo, hi]| {
                let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                mid + half * rng.gen_range(-1.0..1.0)
            });
            Case {
                theta0: x[0],
                r: x[2],
            }
        })
        .collect()
}

/// The task's settling time [s] of one episode (+∞: never settles).
fn settling(pid: &mut ServoPid, case: Case) -> f64 {
    let mut m = Model::new(Params {
        theta0: case.theta0,
        omega0: 0.0,
        ..Params::default()
    })
    .expect("valid");
    let band = (0.02 * (case.theta0 - case.r).abs()).max(FLOOR);
    let mut last_out = None;
    let mut u = [0.0];
    pid.reset();
    for k in 0..=STEPS {
        let e = case.r - m.theta();
        if e.is_nan() || e.abs() > band {
            last_out = Some(k);
        }
        if k == STEPS {
            break;
        }
        pid.act(&[e, m.omega()], &mut u);
        m.set_u(u[0]).expect("finite");
        m.do_step(DT).expect("valid step");
    }
    match last_out {
        Some(k) if k == STEPS => f64::INFINITY,
        Some(k) => (k + 1) as f64 * DT,
        None => 0.0,
    }
}

/// A tuning score over a set of cases.
#[derive(Debug, Clone, Copy)]
struct Score {
    /// Runs that succeed.
    ok: usize,
    /// Runs.
    n: usize,
    /// Runs that never settle.
    never: usize,
    /// Median settling time (never = +∞), s.
    median: f64,
    /// Mean settling time (+∞ if any never settles), s.
    mean: f64,
    /// 95th percentile and largest settling time, s.
    p95: f64,
    max: f64,
}

impl Score {
    fn of(pid: &ServoPid, cases: &[Case]) -> Score {
        let mut pid = *pid;
        let mut ts: Vec<f64> = cases.iter().map(|&c| settling(&mut pid, c)).collect();
        ts.sort_by(f64::total_cmp);
        let n = ts.len();
        let pct = |p: f64| ts[((p / 100.0) * (n - 1) as f64).round() as usize];
        Score {
            ok: ts.iter().filter(|&&t| t <= SUCCESS_TIME).count(),
            n,
            never: ts.iter().filter(|t| t.is_infinite()).count(),
            median: if n % 2 == 1 {
                ts[n / 2]
            } else {
                0.5 * (ts[n / 2 - 1] + ts[n / 2])
            },
            mean: ts.iter().sum::<f64>() / n as f64,
            p95: pct(95.0),
            max: ts[n - 1],
        }
    }

    /// Better first: more successes, then a shorter median, then mean.
    fn rank(&self, other: &Score) -> Ordering {
        other
            .ok
            .cmp(&self.ok)
            .then(self.median.total_cmp(&other.median))
            .then(self.mean.total_cmp(&other.mean))
    }
}

impl std::fmt::Display for Score {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "success {:5.1} % ({}/{}, never {:3})  t_s median {:.2} mean {:.3} p95 {:.2} max {:.2}",
            100.0 * self.ok as f64 / self.n as f64,
            self.ok,
            self.n,
            self.never,
            self.median,
            self.mean,
            self.p95,
            self.max
        )
    }
}

/// Scores every candidate on all cores (results in `pids` order).
fn score_all(pids: &[ServoPid], cases: &[Case]) -> Vec<(Score, ServoPid)> {
    let next = AtomicUsize::new(0);
    let out = Mutex::new(vec![None; pids.len()]);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let i = next.fetch_add(1, AtomicOrdering::Relaxed);
                let Some(p) = pids.get(i) else { break };
                let sc = Score::of(p, cases);
                out.lock().unwrap()[i] = Some((sc, *p));
            });
        }
    });
    out.into_inner()
        .unwrap()
        .into_iter()
        .map(|r| r.expect("scored"))
        .collect()
}

/// The servo crate's 1 rad step test on the model: (2 % settling time [s]
/// or +∞, overshoot [rad], |e| after 2 s [rad]).
fn step_1rad(pid: &ServoPid) -> (f64, f64, f64) {
    const N: usize = 200;
    let mut pid = *pid;
    pid.reset();
    let mut m = Model::new(Params::default()).expect("valid");
    let (mut last_out, mut over) = (None, 0.0_f64);
    let mut u = [0.0];
    for k in 0..N {
        pid.act(&[1.0 - m.theta(), m.omega()], &mut u);
        m.set_u(u[0]).expect("finite");
        m.do_step(DT).expect("valid step");
        over = over.max(m.theta() - 1.0);
        if (1.0 - m.theta()).abs() > 0.02 {
            last_out = Some(k);
        }
    }
    // θ after step k is the sample at (k + 1)·dt: settled from the next
    // sample on, as the task counts (rsddpg_task::settling_time_dt; θ(0)
    // = 0 is outside the band).
    let ts = match last_out {
        Some(k) if k == N - 1 => f64::INFINITY,
        Some(k) => (k + 2) as f64 * DT,
        None => DT,
    };
    (ts, over, (1.0 - m.theta()).abs())
}

fn describe(p: &ServoPid) -> String {
    format!(
        "kp {:6.3} kd {:6.4} ki {:6.2} c {:5.3} {:?}",
        p.kp, p.kd, p.ki, p.dead_zone_comp, p.anti_windup
    )
}

fn step_line(p: &ServoPid) -> String {
    let (ts, over, fin) = step_1rad(p);
    format!("1 rad step: t_s {ts:.2} s, overshoot {over:.4} rad, |e(2 s)| {fin:.1e} rad")
}

/// Pattern search on (kp, kd, ki) from `start`: try ± one lattice step of
/// each gain, move to the best neighbour while it ranks better, then halve
/// the steps (twice).
fn refine(start: (Score, ServoPid), cases: &[Case]) -> (Score, ServoPid) {
    let mut best = start;
    let mut steps = [1.0, 0.05, 2.0]; // kp, kd, ki
    for _ in 0..3 {
        loop {
            let p = best.1;
            let mut cands = Vec::new();
            for (j, d) in steps.iter().enumerate() {
                for sgn in [-1.0, 1.0] {
                    let mut q = p;
                    let g = match j {
                        0 => &mut q.kp,
                        1 => &mut q.kd,
                        _ => &mut q.ki,
                    };
                    // On a 1e-4 lattice: no drift from repeated steps.
                    *g = ((*g + sgn * d) * 1e4).round() / 1e4;
                    if *g >= 0.0 && (j == 2 || *g > 0.0) {
                        cands.push(q);
                    }
                }
            }
            let top = score_all(&cands, cases)
                .into_iter()
                .min_by(|a, b| a.0.rank(&b.0))
                .expect("neighbours");
            if top.0.rank(&best.0) == Ordering::Less {
                best = top;
            } else {
                break;
            }
        }
        for d in &mut steps {
            *d *= 0.5;
        }
    }
    best
}

fn main() {
    let cases = draws(SEED, CASES);
    let validation = draws(VALIDATION_SEED, VALIDATION_CASES);
    let earlier = ServoPid {
        kp: 8.0,
        ki: 2.0,
        kd: 0.8,
        dead_zone_comp: 0.0,
        anti_windup: AntiWindup::SameSign,
        ..ServoPid::default()
    };
    let show = |label: &str, p: &ServoPid| {
        println!("{label}: {}", describe(p));
        println!("  tuning     {}", Score::of(p, &cases));
        println!("  validation {}", Score::of(p, &validation));
        println!("  {}", step_line(p));
    };
    show("earlier single-step tuning", &earlier);

    let kps = [
        4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 23.0, 26.0, 30.0, 35.0, 40.0,
    ];
    let kds = [
        0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.35, 1.5, 1.7, 2.0,
    ];
    let kis = [
        0.0, 3.0, 6.0, 10.0, 15.0, 20.0, 30.0, 50.0, 80.0, 150.0, 300.0,
    ];
    let comps = [0.0, 0.025, 0.05];
    let schemes = [AntiWindup::SameSign, AntiWindup::Saturated];
    let mut grid = Vec::new();
    for &dead_zone_comp in &comps {
        for &anti_windup in &schemes {
            for &kp in &kps {
                for &kd in &kds {
                    for &ki in &kis {
                        grid.push(ServoPid {
                            kp,
                            ki,
                            kd,
                            dead_zone_comp,
                            anti_windup,
                            ..ServoPid::default()
                        });
                    }
                }
            }
        }
    }
    let mut scored = score_all(&grid, &cases);
    scored.sort_by(|a, b| a.0.rank(&b.0));
    println!(
        "\ngrid: {} candidates on {CASES} cases (seed {SEED}); the top 15:",
        grid.len()
    );
    for (s, p) in scored.iter().take(15) {
        println!("  {}  {s}", describe(p));
    }
    println!("best grid point per ki (any structure):");
    for &ki in &kis {
        if let Some((s, p)) = scored.iter().find(|(_, p)| p.ki == ki) {
            println!("  {}  {s}", describe(p));
        }
    }

    println!("\nrefined, per structural variant:");
    let mut refined = Vec::new();
    for &c in &comps {
        for &aw in &schemes {
            let start = *scored
                .iter()
                .find(|(_, p)| p.dead_zone_comp == c && p.anti_windup == aw)
                .expect("every variant is in the grid");
            let r = refine(start, &cases);
            println!("  {}  {}", describe(&r.1), r.0);
            println!("      {}", step_line(&r.1));
            refined.push(r);
        }
    }
    refined.sort_by(|a, b| a.0.rank(&b.0));
    println!();
    show("chosen", &refined[0].1);
    show("current defaults", &ServoPid::default());
}
