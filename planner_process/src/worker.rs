//! The solver thread: HiLQR MPC ([`planner::Mpc`]) on its own rayon pool, fed jobs (a
//! state to plan from) and handing back packed plans.
//!
//! iceoryx2 ports are not `Send`, so the process's main thread owns every port and publishes;
//! this thread owns the solver. Plans travel as boxed `Trajectory` buffers (≈ 310 KB each)
//! from a fixed pool: the main thread returns each buffer after publishing it, so nothing is
//! allocated per plan. An intermediate iterate finds no free buffer only if the main thread
//! lags by the whole pool; it is then skipped (counted), never waited for. The final plan
//! waits for a buffer.

use crate::pack::{PackError, PlanMeta, PlanPacker};
use crossbeam::channel::{bounded, Receiver, Sender};
use dynamics::chart::State;
use dynamics::StanceSet;
use hilqr::solver::{CancelToken, ImprovedIterate};
use hilqr::SolveStatus;
use msgs::Trajectory;
use planner::{Mpc, MpcSettings, A1};
use robot::{NDX, NUM_MOTORS, NX};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Plan buffers in flight between the threads.
pub const PLAN_BUFFERS: usize = 4;

/// A state to plan from.
#[derive(Clone, Copy, Debug)]
pub struct Job {
    /// Robot time of the state, ns (knot 0 of the plan).
    pub t0_robot_ns: u64,
    /// `header.seq` of the estimate.
    pub estimated_state_seq: u64,
    /// The state (model chart).
    pub x: State,
    /// The estimated contact mask as the start mode.
    pub mode: StanceSet,
    /// Monotonic time the job was made, ns.
    pub created_ns: u64,
}

/// How one solve went.
#[derive(Clone, Debug)]
pub struct SolveSummary {
    /// The job's state time, ns.
    pub t0_robot_ns: u64,
    /// The solver's status, or why it could not run.
    pub status: Result<SolveStatus, String>,
    /// Iterations.
    pub iterations: usize,
    /// Final cost.
    pub cost: f64,
    /// Job creation to the final plan's packing, ns.
    pub solve_ns: u64,
    /// Warm start (the previous solution shifted) rather than the target.
    pub warm: bool,
    /// Intermediate iterates handed over.
    pub intermediates: u32,
    /// Intermediate iterates skipped: no free buffer, or not packable (non-finite).
    pub skipped: u32,
    /// Why the final plan could not be packed (nothing is published for it).
    pub pack_error: Option<PackError>,
}

/// From the solver thread.
pub enum FromWorker {
    /// A plan to publish (return the buffer on the `free` channel afterwards).
    Plan(Box<Trajectory>),
    /// A solve ended (after its final plan, if any).
    Done(SolveSummary),
}

/// The main thread's handles.
pub struct WorkerHandles {
    /// Jobs in (one at a time: send only when the previous one is `Done`).
    pub jobs: Sender<Job>,
    /// Plans and summaries out.
    pub out: Receiver<FromWorker>,
    /// Published buffers back.
    pub free: Sender<Box<Trajectory>>,
    /// Cancels the solve in progress (real time).
    pub cancel: CancelToken,
    /// The thread.
    pub thread: std::thread::JoinHandle<()>,
}

struct Shared {
    packer: PlanPacker,
    meta: PlanMeta,
    free: Receiver<Box<Trajectory>>,
    recycle: Sender<Box<Trajectory>>,
    out: Sender<FromWorker>,
    publish_intermediate: bool,
    next_id: u64,
    intermediates: u32,
    skipped: u32,
    /// The lead, ns, and the robot time (s) of the job being solved: an iterate whose knot 0 is
    /// after the job's time was planned from the predicted state (`MpcSettings::lead_knots`).
    lead_ns: u64,
    job_t0_s: f64,
}

impl Shared {
    /// Robot time of knot 0 of an iterate whose own clock starts at `t0_s`.
    fn knot0_ns(&self, t0_s: f64) -> u64 {
        if t0_s > self.job_t0_s + 1e-6 {
            self.meta.t0_robot_ns + self.lead_ns
        } else {
            self.meta.t0_robot_ns
        }
    }
}

impl Shared {
    fn take_id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }
}

/// Builds the planner's pool: `threads` workers, pinned round robin to `cores` (if any).
pub fn thread_pool(threads: usize, cores: &[usize]) -> Result<Arc<rayon::ThreadPool>, rayon::ThreadPoolBuildError> {
    let ids = core_affinity::get_core_ids().unwrap_or_default();
    let pins: Vec<core_affinity::CoreId> = cores.iter().filter_map(|c| ids.iter().find(|id| id.id == *c).copied()).collect();
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("planner-{i}"))
        .start_handler(move |i| {
            if let Some(core) = pins.get(i % pins.len().max(1)) {
                core_affinity::set_for_current(*core);
            }
        })
        .build()
        .map(Arc::new)
}

/// The MPC on `gait` when given, else on the stand (the target's gain schedule is computed
/// here); `gait_start_s` pins the gait's knot 0 to that robot time (`gait-start-s`; None: the
/// first solve's time).
pub fn build_mpc(
    a1: &A1,
    settings: MpcSettings,
    gait: Option<&planner::Gait>,
    gait_start_s: Option<f64>,
    pool: Arc<rayon::ThreadPool>,
) -> Result<Mpc, planner::ProblemError> {
    let mut mpc = match gait {
        Some(g) => Mpc::gait(a1, settings, g, Some(pool))?,
        None => Mpc::new(a1, settings, Some(pool))?,
    };
    if let Some(t) = gait_start_s {
        mpc.problem.pin_origin(t);
    }
    Ok(mpc)
}

/// Builds the MPC ([`build_mpc`], before the first state) and starts the solver thread.
pub fn spawn(
    a1: &A1,
    settings: MpcSettings,
    gait: Option<&planner::Gait>,
    gait_start_s: Option<f64>,
    pool: Arc<rayon::ThreadPool>,
    publish_intermediate: bool,
) -> Result<WorkerHandles, planner::ProblemError> {
    let mut mpc = build_mpc(a1, settings, gait, gait_start_s, pool)?;
    let cancel = mpc.problem.solver.cancel_token();
    let (jobs_tx, jobs_rx) = bounded::<Job>(1);
    let (out_tx, out_rx) = bounded::<FromWorker>(2 * PLAN_BUFFERS + 2);
    let (free_tx, free_rx) = bounded::<Box<Trajectory>>(PLAN_BUFFERS);
    for _ in 0..PLAN_BUFFERS {
        free_tx.send(Trajectory::new_boxed()).expect("the channel holds the pool");
    }
    let integrator = mpc.problem.solver.settings.integrator;
    let lead_ns = (settings.lead_knots as f64 * settings.problem.dt * 1e9).round() as u64;
    let packer = PlanPacker::new(a1, integrator, settings.problem.horizon, mpc.problem.solver.settings.max_segments);
    let meta = PlanMeta {
        trajectory_id: 0,
        t0_robot_ns: 0,
        estimated_state_seq: 0,
        iteration: 0,
        converged: false,
        final_plan: false,
        solve_start_ns: 0,
        solve_duration_ns: 0,
    };
    let shared = Arc::new(Mutex::new(Shared {
        packer,
        meta,
        free: free_rx,
        recycle: free_tx.clone(),
        out: out_tx,
        publish_intermediate,
        next_id: 0,
        intermediates: 0,
        skipped: 0,
        lead_ns,
        job_t0_s: 0.0,
    }));
    let hook = Arc::clone(&shared);
    mpc.problem.solver.set_iterate_callback(Some(Box::new(move |it: &ImprovedIterate<'_, StanceSet, NX, NDX, NUM_MOTORS>| {
        let Ok(mut s) = hook.lock() else { return };
        if !s.publish_intermediate {
            return;
        }
        let Ok(mut buf) = s.free.try_recv() else {
            s.skipped += 1;
            return;
        };
        let id = s.take_id();
        let meta = PlanMeta {
            trajectory_id: id,
            t0_robot_ns: s.knot0_ns(it.trajectory.t0),
            iteration: it.iteration as u32,
            final_plan: false,
            converged: false,
            solve_duration_ns: it.elapsed.as_nanos() as u64,
            ..s.meta
        };
        let gk = |k: usize| it.rollout.gain_knots.get(k).copied().unwrap_or(k);
        match s.packer.pack(&mut buf, it.trajectory, it.gains, it.rollout, &gk, &meta) {
            Ok(()) => {
                s.intermediates += 1;
                let _ = s.out.send(FromWorker::Plan(buf));
            }
            Err(_) => {
                s.skipped += 1;
                let _ = s.recycle.send(buf);
            }
        }
    })));
    let thread = std::thread::Builder::new()
        .name("planner-solve".into())
        .spawn(move || {
            while let Ok(job) = jobs_rx.recv() {
                let summary = solve_one(&mut mpc, &shared, &job);
                let Ok(s) = shared.lock() else { return };
                if s.out.send(FromWorker::Done(summary)).is_err() {
                    return;
                }
            }
        })
        .expect("spawning the solver thread");
    Ok(WorkerHandles { jobs: jobs_tx, out: out_rx, free: free_tx, cancel, thread })
}

impl SolveSummary {
    fn failed(t0: u64, why: &str) -> Self {
        Self {
            t0_robot_ns: t0,
            status: Err(why.into()),
            iterations: 0,
            cost: f64::NAN,
            solve_ns: 0,
            warm: false,
            intermediates: 0,
            skipped: 0,
            pack_error: None,
        }
    }
}

fn solve_one(mpc: &mut Mpc, shared: &Arc<Mutex<Shared>>, job: &Job) -> SolveSummary {
    {
        let Ok(mut s) = shared.lock() else { return SolveSummary::failed(job.t0_robot_ns, "poisoned") };
        s.meta = PlanMeta {
            trajectory_id: 0,
            t0_robot_ns: job.t0_robot_ns,
            estimated_state_seq: job.estimated_state_seq,
            iteration: 0,
            converged: false,
            final_plan: false,
            solve_start_ns: job.created_ns,
            solve_duration_ns: 0,
        };
        s.intermediates = 0;
        s.skipped = 0;
        s.job_t0_s = job.t0_robot_ns as f64 * 1e-9;
    }
    let (warm_before, _) = mpc.starts();
    let report = mpc.solve(job.t0_robot_ns as f64 * 1e-9, &job.x, job.mode);
    let warm = mpc.starts().0 > warm_before;
    let Ok(mut s) = shared.lock() else { return SolveSummary::failed(job.t0_robot_ns, "poisoned") };
    let report = match report {
        Ok(r) => r,
        Err(e) => {
            mpc.reset();
            return SolveSummary { warm, ..SolveSummary::failed(job.t0_robot_ns, &e.to_string()) };
        }
    };
    let mut summary = SolveSummary {
        t0_robot_ns: job.t0_robot_ns,
        status: Ok(report.status),
        iterations: report.iterations,
        cost: report.cost,
        solve_ns: 0,
        warm,
        intermediates: s.intermediates,
        skipped: s.skipped,
        pack_error: None,
    };
    if report.status == SolveStatus::NumericalFailure || !report.cost.is_finite() {
        // Nothing trustworthy to publish; the next solve starts from the target.
        mpc.reset();
        return summary;
    }
    // The final plan waits for a buffer: the main thread returns every one it publishes.
    let Ok(mut buf) = s.free.recv_timeout(Duration::from_secs(5)) else {
        summary.status = Err("no free plan buffer (the main thread stopped?)".into());
        return summary;
    };
    let id = s.take_id();
    let now = msgs::monotonic_ns();
    let meta = PlanMeta {
        trajectory_id: id,
        t0_robot_ns: s.knot0_ns(mpc.problem.solver.trajectory().t0),
        iteration: report.iterations as u32,
        converged: report.status == SolveStatus::Converged,
        final_plan: true,
        solve_duration_ns: now.saturating_sub(job.created_ns),
        ..s.meta
    };
    let solver = &mpc.problem.solver;
    let gk = |k: usize| solver.tracking_gain_knot(k);
    summary.solve_ns = meta.solve_duration_ns;
    match s.packer.pack(&mut buf, solver.trajectory(), solver.gains(), solver.reference_rollout(), &gk, &meta) {
        Ok(()) => {
            let _ = s.out.send(FromWorker::Plan(buf));
        }
        Err(e) => {
            summary.pack_error = Some(e);
            mpc.reset();
            let _ = s.recycle.send(buf);
        }
    }
    summary
}
